"""CDR of ``/formation/markers`` straight from :class:`~fwds_sim.wire.markers.Shape` records.

Serializing a ``visualization_msgs/MarkerArray`` through message objects costs a Python object
per trail point (a robot's trail has up to 200); written directly, a marker is a few packed
numbers and its points one numpy buffer. The bytes are those rosbags serializes the same
message to, and rclpy too but for the alignment padding it leaves uninitialised (tested).

Layout of one ``Marker`` (ROS 2 Jazzy), after a ``uint32`` count of them: ``header`` (stamp,
``frame_id`` = the world frame), ``ns``, ``int32 id, type, action``, ``pose`` (3 + 4
``float64``), ``scale`` (3 ``float64``), ``color`` (4 ``float32``), ``lifetime`` (``int32,
uint32``), ``bool frame_locked``, ``points`` (count, 3 ``float64`` each), ``colors`` (count),
``texture_resource``, ``texture`` (a ``CompressedImage``: header, ``format``, ``data``),
``uv_coordinates`` (count), ``text``, ``mesh_resource``, ``mesh_file`` (``filename``,
``data``), ``bool mesh_use_embedded_materials``; everything not in a :class:`Shape` is empty
or zero. A primitive is aligned to its size counted from the end of the encapsulation header.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from functools import cache

import numpy as np

from fwds_sim.wire.cdr import ENCAPSULATION
from fwds_sim.wire.contract import WORLD_FRAME
from fwds_sim.wire.markers import ADD, Shape
from fwds_sim.wire.time import stamp_parts

_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_KIND = struct.Struct("<iii")
_POSE_SCALE_COLOUR = struct.Struct("<10d4f")
"""Position, orientation, scale (float64), then colour (float32)."""
_START = len(ENCAPSULATION)
"""Alignment counts from here: the end of the encapsulation header."""


def _pad(out: bytearray, size: int) -> None:
    out += bytes(-(len(out) - _START) % size)


@cache
def _string(text: str) -> bytes:
    data = text.encode()
    return _U32.pack(len(data) + 1) + data + b"\x00"


def _empty_tail() -> bytes:
    """The bytes after ``points`` of a marker with no colours, texture, text or mesh. Each
    piece aligns to 4 at most, so from any 4-aligned offset they are these."""
    out = bytearray(ENCAPSULATION)

    def count(value: int = 0) -> None:
        _pad(out, 4)
        out.extend(_U32.pack(value))

    def string() -> None:
        _pad(out, 4)
        out.extend(_string(""))

    count()  # colors
    string()  # texture_resource
    _pad(out, 4)
    out += _STAMP.pack(0, 0)  # texture.header.stamp
    string()  # texture.header.frame_id
    string()  # texture.format
    count()  # texture.data
    count()  # uv_coordinates
    string()  # text
    string()  # mesh_resource
    string()  # mesh_file.filename
    count()  # mesh_file.data
    out.append(0)  # mesh_use_embedded_materials
    return bytes(out[_START:])


_TAIL = _empty_tail()


def marker_array_cdr(stamp_ns: int, shapes: Sequence[Shape]) -> bytes:
    """The CDR of one ``/formation/markers`` message: ``shapes`` stamped ``stamp_ns`` (ns)."""
    header = _STAMP.pack(*stamp_parts(stamp_ns)) + _string(WORLD_FRAME)
    out = bytearray(ENCAPSULATION)
    out += _U32.pack(len(shapes))
    for shape in shapes:
        _pad(out, 4)
        out += header
        _pad(out, 4)
        out += _string(shape.robot)
        _pad(out, 4)
        out += _KIND.pack(shape.marker_id, shape.kind, ADD)
        _pad(out, 8)
        half = 0.5 * shape.yaw
        out += _POSE_SCALE_COLOUR.pack(shape.x, shape.y, 0.0, 0.0, 0.0, math.sin(half),
                                       math.cos(half), *shape.scale, *shape.rgba)
        out += _STAMP.pack(0, 0)  # lifetime: forever
        out.append(0)  # frame_locked
        _pad(out, 4)
        out += _U32.pack(len(shape.points))
        if shape.points:
            _pad(out, 8)
            points = np.zeros((len(shape.points), 3), dtype="<f8")
            points[:, :2] = shape.points
            out += points.tobytes()
        out += _TAIL
    return bytes(out)
