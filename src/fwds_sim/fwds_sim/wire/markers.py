"""``/formation/markers``: each robot's footprint, front-wheel direction, trail and target, as
``visualization_msgs/MarkerArray`` (opens in Foxglove's 3D panel), built over a message kit
(:mod:`fwds_sim.wire.kit`) so the leader driver and the batch bag writer draw the same.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Sequence
from typing import Any

from fwds_kinematics.state import Posture
from fwds_sim.wire.contract import MARKER_ARRAY_TYPE, WORLD_FRAME
from fwds_sim.wire.encode import Encoder

TRAIL_LENGTH = 200
"""Front-point positions in a robot's trail marker, one per marker period."""

Rgb = tuple[float, float, float]
LEADER_RGB: Rgb = (0.85, 0.20, 0.18)
FOLLOWER_RGB: tuple[Rgb, ...] = ((0.16, 0.42, 0.85), (0.15, 0.62, 0.30), (0.90, 0.58, 0.10),
                                 (0.58, 0.30, 0.78), (0.10, 0.65, 0.70), (0.55, 0.40, 0.25))

# Marker ids inside each robot's namespace: stable, so each array replaces the previous one.
BODY_ID, WHEEL_ID, TRAIL_ID, TARGET_ID = 0, 1, 2, 3
# visualization_msgs/Marker's type and action constants.
ARROW, SPHERE, LINE_STRIP = 0, 2, 4
ADD = 0

_MARKER = "visualization_msgs/msg/Marker"
_POINT = "geometry_msgs/msg/Point"
_VECTOR = "geometry_msgs/msg/Vector3"
_POSE = "geometry_msgs/msg/Pose"


def robot_colours(followers: int) -> list[Rgb]:
    """The leader's colour, then one per follower (the palette repeats)."""
    return [LEADER_RGB, *itertools.islice(itertools.cycle(FOLLOWER_RGB), followers)]


class Artist:
    """One robot's markers: body outline, front-wheel arrow, trail and (followers) target.

    Sizes scale with the wheelbase ``d`` (m): the body is a rectangle from the rear axle to the
    front point, 0.3 d wide, with a margin of 0.05 d all round. The trail keeps the front point
    of the last :data:`TRAIL_LENGTH` calls of :meth:`markers`.
    """

    def __init__(self, encoder: Encoder, name: str, wheelbase: float, rgb: Rgb) -> None:
        d = wheelbase
        margin, half_width = 0.05 * d, 0.15 * d + 0.05 * d
        self._encoder = encoder
        make = self._make = encoder.kit.make
        self._name = name
        self._outline = [make(_POINT, x=x, y=y) for x, y in (
            (margin, half_width), (-d - margin, half_width), (-d - margin, -half_width),
            (margin, -half_width), (margin, half_width))]
        self._line = make(_VECTOR, x=0.04 * d)
        self._arrow = make(_VECTOR, x=0.5 * d, y=0.06 * d, z=0.12 * d)
        self._sphere = make(_VECTOR, x=0.2 * d, y=0.2 * d, z=0.2 * d)
        self._colour, self._dark = self._rgba(rgb), self._rgba(rgb, scale=0.5)
        self._faint = self._rgba(rgb, alpha=0.5)
        self._trail: deque[Any] = deque(maxlen=TRAIL_LENGTH)

    def _rgba(self, rgb: Rgb, scale: float = 1.0, alpha: float = 1.0) -> Any:
        return self._make("std_msgs/msg/ColorRGBA", r=scale * rgb[0], g=scale * rgb[1],
                          b=scale * rgb[2], a=alpha)

    def _marker(self, header: Any, marker_id: int, kind: int, pose: Any, scale: Any,
                colour: Any, points: list[Any] | None = None) -> Any:
        return self._make(_MARKER, header=header, ns=self._name, id=marker_id, type=kind,
                          action=ADD, pose=pose, scale=scale, color=colour, points=points or [])

    def markers(self, stamp_ns: int, posture: Posture,
                target: tuple[float, float] | None) -> list[Any]:
        """The markers at ``posture``; ``target`` is a follower's reference point (m)."""
        make, yaw = self._make, self._encoder.yaw
        header = self._encoder.header(stamp_ns, WORLD_FRAME)
        theta, phi = float(posture.theta), float(posture.phi)
        front = make(_POINT, x=float(posture.x), y=float(posture.y))
        self._trail.append(front)
        out = [
            self._marker(header, BODY_ID, LINE_STRIP,
                         make(_POSE, position=front, orientation=yaw(theta)), self._line,
                         self._colour, self._outline),
            self._marker(header, WHEEL_ID, ARROW,
                         make(_POSE, position=front, orientation=yaw(theta + phi)), self._arrow,
                         self._dark),
            self._marker(header, TRAIL_ID, LINE_STRIP, make(_POSE), self._line, self._faint,
                         list(self._trail)),
        ]
        if target is not None:
            at = make(_POSE, position=make(_POINT, x=target[0], y=target[1]))
            out.append(self._marker(header, TARGET_ID, SPHERE, at, self._sphere, self._faint))
        return out


def marker_array(encoder: Encoder, markers: Sequence[Any]) -> Any:
    """``/formation/markers``: the markers of every robot, one message."""
    return encoder.kit.make(MARKER_ARRAY_TYPE, markers=list(markers))
