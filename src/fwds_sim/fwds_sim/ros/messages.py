"""The wire layer bound to rclpy: the contract's encoders building rclpy messages, and the
wire's readers and records, under one name for the nodes (``from fwds_sim.ros import
messages as msgs``).

The readers of the nodes' inputs take an rclpy message or its CDR (a raw subscription's):
CDR of the contract's layout is read in place (:mod:`fwds_sim.wire.decode_cdr`), any other
deserialized by rclpy and read by field; the same checks and readings either way."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from functools import cache
from typing import Any, TypeVar

from rclpy.serialization import deserialize_message

from fwds_kinematics.state import ModelKind, RobotParams
from fwds_sim.wire import decode
from fwds_sim.wire.contract import JOINT_STATE_TYPE, ODOMETRY_TYPE
from fwds_sim.wire.decode import (
    CommandReading,
    JointReading,
    OdomReading,
    PostureReading,
    car_posture,
    parse_clock,
)
from fwds_sim.wire.decode_cdr import (
    read_cmd_drive,
    read_joint_states,
    read_leader_posture,
    read_odometry,
)
from fwds_sim.wire.encode import CarState, Encoder
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.markers import (
    BODY_ID,
    TARGET_ID,
    TRAIL_ID,
    TRAIL_LENGTH,
    WHEEL_ID,
    Artist,
    marker_array_cdr,
    robot_colours,
)
from fwds_sim.wire.status import (
    CarStatus,
    ControllerStatus,
    DriverStatus,
    fields_of,
    parse_car_status,
    parse_diagnostic_array,
)
from fwds_sim.wire.time import from_time, header_stamp_ns, nanoseconds


@cache
def message_class(msgtype: str) -> Any:
    """The rclpy class of ``pkg/msg/Type``; ImportError or AttributeError if not installed."""
    package, _, name = msgtype.rpartition("/")
    return getattr(importlib.import_module(package.replace("/", ".")), name)


@cache
def _octet_fields(msgtype: str) -> frozenset[str]:
    types: dict[str, str] = message_class(msgtype).get_fields_and_field_types()
    return frozenset(name for name, kind in types.items() if kind == "octet")


class RclpyKit:
    """Builds rclpy messages (:class:`fwds_sim.wire.kit.MessageKit`); a ``byte`` field given
    an int gets the one byte rclpy stores."""

    def make(self, msgtype: str, /, **fields: Any) -> Any:
        for name in _octet_fields(msgtype) & fields.keys():
            fields[name] = bytes((fields[name],))
        return message_class(msgtype)(**fields)


R = TypeVar("R")


def _message(raw: bytes, msgtype: str) -> Any:
    try:
        return deserialize_message(raw, message_class(msgtype))
    except RuntimeError as error:  # rclpy's RMWError: not a message of that type
        raise BadMessageError(RejectReason.MALFORMED, f"not a {msgtype}: {error}") from None


def _read(msg: Any, in_place: Callable[[bytes], R | None], msgtype: str,
          by_field: Callable[[Any], R]) -> R:
    """A message's reading, or its CDR's: in place for the contract's layout, else by field
    after rclpy deserializes it."""
    if isinstance(msg, bytes):
        reading = in_place(msg)
        if reading is not None:
            return reading
        msg = _message(msg, msgtype)
    return by_field(msg)


def parse_odometry(msg: Any, name: str) -> OdomReading:
    """:func:`fwds_sim.wire.decode.parse_odometry` of a message or its CDR."""
    return _read(msg, lambda raw: read_odometry(raw, name), ODOMETRY_TYPE,
                 lambda m: decode.parse_odometry(m, name))


def parse_joint_states(msg: Any, model: ModelKind | None) -> JointReading:
    """:func:`fwds_sim.wire.decode.parse_joint_states` of a message or its CDR."""
    return _read(msg, lambda raw: read_joint_states(raw, model), JOINT_STATE_TYPE,
                 lambda m: decode.parse_joint_states(m, model))


def parse_cmd_drive(msg: Any, robot: RobotParams) -> CommandReading:
    """:func:`fwds_sim.wire.decode.parse_cmd_drive` of a message or its CDR."""
    return _read(msg, lambda raw: read_cmd_drive(raw, robot), JOINT_STATE_TYPE,
                 lambda m: decode.parse_cmd_drive(m, robot))


def parse_leader_posture(msg: Any, wheelbase: float) -> PostureReading:
    """:func:`fwds_sim.wire.decode.parse_leader_posture` of a message or its CDR."""
    return _read(msg, lambda raw: read_leader_posture(raw, wheelbase), JOINT_STATE_TYPE,
                 lambda m: decode.parse_leader_posture(m, wheelbase))


ENCODE = Encoder(RclpyKit())
"""The contract's encoders, building rclpy messages."""

clock = ENCODE.clock
odometry = ENCODE.odometry
joint_states = ENCODE.joint_states
cmd_drive = ENCODE.cmd_drive
leader_posture = ENCODE.leader_posture
controller_status = ENCODE.controller_status
car_status = ENCODE.car_status
driver_status = ENCODE.driver_status
diagnostic_array = ENCODE.diagnostic_array
to_time = ENCODE.time


__all__ = [
    "BODY_ID", "ENCODE", "TARGET_ID", "TRAIL_ID", "TRAIL_LENGTH", "WHEEL_ID", "Artist",
    "BadMessageError", "CarState", "CarStatus", "CommandReading", "ControllerStatus",
    "DriverStatus", "JointReading", "OdomReading", "PostureReading", "RclpyKit", "RejectReason",
    "car_posture", "car_status", "clock", "cmd_drive",
    "controller_status", "diagnostic_array", "driver_status", "fields_of", "from_time",
    "header_stamp_ns", "joint_states", "leader_posture", "marker_array_cdr", "message_class",
    "nanoseconds", "odometry", "parse_car_status", "parse_clock", "parse_cmd_drive",
    "parse_diagnostic_array", "parse_joint_states",
    "parse_leader_posture", "parse_odometry", "robot_colours",
]
