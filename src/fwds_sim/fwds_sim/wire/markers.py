"""``/formation/markers``: each robot's footprint, front-wheel direction, trail and target, and
the scenario's obstacles, as
``visualization_msgs/MarkerArray`` (opens in Foxglove's 3D panel). An :class:`Artist` says what
to draw as plain :class:`Shape` records; :func:`marker_array_cdr` writes them as the message's
bytes, which the leader driver publishes and the batch bag writer records.

Serializing a ``MarkerArray`` through message objects costs a Python object per trail point (a
robot's trail has up to 200); written directly, a marker is a few packed numbers and its points
one numpy buffer. The bytes are those rosbags serializes the same message to, and rclpy too but
for the alignment padding it leaves uninitialised (tested).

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

import itertools
import math
import struct
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np

from fwds_kinematics.obstacles import CircleObstacle, Obstacle
from fwds_kinematics.state import Posture
from fwds_sim.wire.cdr import ENCAPSULATION
from fwds_sim.wire.contract import WORLD_FRAME
from fwds_sim.wire.time import stamp_parts

TRAIL_LENGTH = 200
"""Front-point positions in a robot's trail marker, one per marker period."""

Rgb = tuple[float, float, float]
LEADER_RGB: Rgb = (0.85, 0.20, 0.18)
FOLLOWER_RGB: tuple[Rgb, ...] = ((0.16, 0.42, 0.85), (0.15, 0.62, 0.30), (0.90, 0.58, 0.10),
                                 (0.58, 0.30, 0.78), (0.10, 0.65, 0.70), (0.55, 0.40, 0.25))

Rgba = tuple[float, float, float, float]
Vector = tuple[float, float, float]

# Marker ids inside each robot's namespace: stable, so each array replaces the previous one.
BODY_ID, WHEEL_ID, TRAIL_ID, TARGET_ID = 0, 1, 2, 3
# visualization_msgs/Marker's type and action constants.
ARROW, SPHERE, LINE_STRIP = 0, 2, 4
ADD = 0


def robot_colours(followers: int) -> list[Rgb]:
    """The leader's colour, then one per follower (the palette repeats)."""
    return [LEADER_RGB, *itertools.islice(itertools.cycle(FOLLOWER_RGB), followers)]


@dataclass(frozen=True)
class Shape:
    """One ``visualization_msgs/Marker`` (action ADD, in the world frame) as plain numbers.

    ``robot`` is its namespace, ``marker_id`` one of the ``*_ID`` and ``kind`` its type; the
    pose is the position ``(x, y)`` (m) and heading ``yaw`` (rad, a rotation about z); ``scale``
    (m) and ``rgba`` (each 0-1) as the message has them; ``points`` (m) the line strip's
    vertices in the marker's frame.
    """

    robot: str
    marker_id: int
    kind: int
    x: float
    y: float
    yaw: float
    scale: Vector
    rgba: Rgba
    points: tuple[tuple[float, float], ...] = ()


class Artist:
    """One robot's markers: body outline, front-wheel arrow, trail and (followers) target.

    Sizes scale with the wheelbase ``d`` (m): the body is a rectangle from the rear axle to the
    front point, 0.3 d wide, with a margin of 0.05 d all round. The trail keeps the front point
    of the last :data:`TRAIL_LENGTH` calls of :meth:`shapes`.
    """

    def __init__(self, name: str, wheelbase: float, rgb: Rgb) -> None:
        d = wheelbase
        margin, half_width = 0.05 * d, 0.15 * d + 0.05 * d
        self._name = name
        self._outline = ((margin, half_width), (-d - margin, half_width),
                         (-d - margin, -half_width), (margin, -half_width), (margin, half_width))
        self._line: Vector = (0.04 * d, 0.0, 0.0)
        self._arrow: Vector = (0.5 * d, 0.06 * d, 0.12 * d)
        self._sphere: Vector = (0.2 * d, 0.2 * d, 0.2 * d)
        self._colour: Rgba = (*rgb, 1.0)
        self._dark: Rgba = (0.5 * rgb[0], 0.5 * rgb[1], 0.5 * rgb[2], 1.0)
        self._faint: Rgba = (*rgb, 0.5)
        self._trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_LENGTH)

    def shapes(self, posture: Posture, target: tuple[float, float] | None) -> list[Shape]:
        """The markers at ``posture``; ``target`` is a follower's reference point (m)."""
        x, y = float(posture.x), float(posture.y)
        theta, phi = float(posture.theta), float(posture.phi)
        self._trail.append((x, y))
        name = self._name
        out = [
            Shape(name, BODY_ID, LINE_STRIP, x, y, theta, self._line, self._colour,
                  self._outline),
            Shape(name, WHEEL_ID, ARROW, x, y, theta + phi, self._arrow, self._dark),
            Shape(name, TRAIL_ID, LINE_STRIP, 0.0, 0.0, 0.0, self._line, self._faint,
                  tuple(self._trail)),
        ]
        if target is not None:
            out.append(Shape(name, TARGET_ID, SPHERE, target[0], target[1], 0.0, self._sphere,
                             self._faint))
        return out


OBSTACLES_NS = "obstacles"
"""The namespace of the obstacles' outlines (marker id: the obstacle's place in the scenario)."""
OBSTACLE_RGBA: Rgba = (0.45, 0.45, 0.45, 1.0)
CIRCLE_SIDES = 48


def obstacle_shapes(obstacles: Sequence[Obstacle]) -> list[Shape]:
    """Each obstacle's outline, a closed line strip in the world frame (a circle as a polygon
    of :data:`CIRCLE_SIDES`)."""
    shapes = []
    for i, obstacle in enumerate(obstacles):
        if isinstance(obstacle, CircleObstacle):
            turns = [2.0 * math.pi * k / CIRCLE_SIDES for k in range(CIRCLE_SIDES)]
            points = [(obstacle.x + obstacle.radius * math.cos(a),
                       obstacle.y + obstacle.radius * math.sin(a)) for a in turns]
        else:
            points = list(obstacle.vertices)
        shapes.append(Shape(OBSTACLES_NS, i, LINE_STRIP, 0.0, 0.0, 0.0, (0.05, 0.0, 0.0),
                            OBSTACLE_RGBA, (*points, points[0])))
    return shapes


# --- the message's bytes -------------------------------------------------------------------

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
