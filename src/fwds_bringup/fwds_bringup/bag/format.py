"""The rosbag2 format as this project writes and reads it, without rclpy (the ``custom_data``
keys are :mod:`fwds_bringup.bag.keys`): the typestore, the rosbags message kit, the QoS
offered on each topic as rosbag2 metadata records it, and the reading of ``/diagnostics``
payloads.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Callable
from functools import cache
from typing import Any

import numpy as np
from rosbags.interfaces import (
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from fwds_sim.wire.contract import DIAGNOSTIC_ARRAY_TYPE
from fwds_sim.wire.errors import BadMessageError
from fwds_sim.wire.qos import QosSpec
from fwds_sim.wire.status import StatusFields, fields_of, parse_diagnostic_array
from fwds_sim.wire.time import NS_PER_S

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
"""The message types of ROS 2 Jazzy, for (de)serializing and for connections' definitions."""

@functools.cache
def definition(msgtype: str) -> tuple[str, str]:
    """``msgtype``'s ROS 2 message definition (``ros2msg``: its fields, then each nested
    type's) and type hash (RIHS01), as a bag and a live server give them; made once a type."""
    text, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    return text, TYPESTORE.hash_rihs01(msgtype)


DECODE_ERRORS = (SerdeError, ValueError, IndexError, KeyError, struct.error, UnicodeError)
"""What rosbags' ``deserialize_cdr`` raises on a payload it cannot read (its own error
wrapping the struct and Unicode ones, and those it lets through)."""

_UNSPECIFIED = QosTime(sec=0, nsec=0)  # rmw's "unspecified": the default (infinite) duration


def offered(spec: QosSpec) -> Qos:
    """A QoS class as the offered QoS of rosbag2 metadata (the deadline left unspecified, as
    the project's publishers offer it outside realtime)."""
    return Qos(QosHistory.KEEP_ALL if spec.keep_all else QosHistory.KEEP_LAST, spec.depth,
               QosReliability.RELIABLE if spec.reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if spec.transient_local else QosDurability.VOLATILE,
               _UNSPECIFIED, _UNSPECIFIED, QosLiveliness.AUTOMATIC, _UNSPECIFIED, False)


# Defaults that ROS message definitions give other than zero, for the fields left unset.
_ROS_DEFAULTS = {"geometry_msgs/msg/Quaternion": {"w": 1.0}}
_DTYPES = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8, "octet": np.uint8,
           "float32": np.float32, "float64": np.float64, "int8": np.int8, "uint8": np.uint8,
           "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
           "int64": np.int64, "uint64": np.uint64}

_Field = tuple[str, Callable[[], Any], Callable[[Any], Any]]
"""A field's name, its default's factory, and the conversion of a given value."""


def _same(value: Any) -> Any:
    return value


def _base_default(kind: str) -> Callable[[], Any]:
    if kind == "string":
        return str
    if kind == "bool":
        return bool
    return float if kind.startswith("float") else int


def _field(name: str, node: tuple[Any, Any]) -> _Field:
    nodetype, spec = node
    if nodetype == Nodetype.BASE:
        return name, _base_default(spec[0]), _same
    if nodetype == Nodetype.NAME:
        return name, lambda: ROSBAGS_KIT.make(spec), _same
    (inner_type, inner), length = spec
    if inner_type == Nodetype.BASE and inner[0] != "string":
        dtype = _DTYPES[inner[0]]
        size = length if nodetype == Nodetype.ARRAY else 0
        return name, lambda: np.zeros(size, dtype=dtype), lambda v: np.asarray(v, dtype=dtype)
    if nodetype == Nodetype.ARRAY:
        element = _field(name, (inner_type, inner))[1]
        return name, lambda: [element() for _ in range(length)], list
    return name, list, list


class RosbagsKit:
    """Builds rosbags message objects (:class:`fwds_sim.wire.kit.MessageKit`): unset fields get
    the ROS defaults, numeric sequences become the numpy arrays rosbags serializes."""

    @staticmethod
    @cache
    def _fields(msgtype: str) -> tuple[type[Any], tuple[_Field, ...]]:
        _, fields = TYPESTORE.fielddefs[msgtype]
        return TYPESTORE.types[msgtype], tuple(_field(name, node) for name, node in fields)

    def make(self, msgtype: str, /, **fields: Any) -> Any:
        cls, definition = self._fields(msgtype)
        defaults = _ROS_DEFAULTS.get(msgtype, {})
        return cls(**{
            name: convert(fields[name]) if name in fields
            else defaults[name] if name in defaults else default()
            for name, default, convert in definition})


ROSBAGS_KIT = RosbagsKit()
"""The one rosbags kit (its field tables are cached per type)."""


def serialize(message: Any) -> bytes:
    """A rosbags message's CDR bytes (little endian)."""
    return bytes(TYPESTORE.serialize_cdr(message, message.__msgtype__))


def diagnostics(raw: bytes) -> tuple[int, list[StatusFields]]:
    """A ``/diagnostics`` payload's stamp (ns) and statuses: read directly
    (:mod:`fwds_sim.wire.status`), or by rosbags where that refuses it (another encoding,
    from another tool). Raises :class:`BadMessageError` if neither can read it."""
    try:
        return parse_diagnostic_array(raw)
    except BadMessageError as error:
        try:
            array: Any = TYPESTORE.deserialize_cdr(raw, DIAGNOSTIC_ARRAY_TYPE)
        except DECODE_ERRORS:
            raise error from None
        stamp = array.header.stamp
        return stamp.sec * NS_PER_S + stamp.nanosec, [fields_of(s) for s in array.status]
