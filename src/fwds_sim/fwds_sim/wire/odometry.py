"""``/<robot>/odom``: a car's ``nav_msgs/Odometry`` (docs/dds_stack.md, "Topics").

Frame ``world``, child ``<robot>/base_link``; pose = the front point (x, y) and the heading
``theta`` as a planar quaternion; twist = the front point's velocity in the body frame,
``(V cos phi, V sin phi)``, and the yaw rate ``theta' = V sin phi / d`` (eq. (4); eq. (2)
moved to the front point). SI units, stamps in integer nanoseconds.

The message's one home: its numbers, the message built over a kit (rclpy's or rosbags'), its
layout and bytes one message at a time (for a car node) or a whole topic at once (for the
batch bag writer), its checks and reading from a message object or straight from its bytes,
and a whole topic read back (for the bag analysis).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Any

import numpy as np

from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.state import Posture, RobotParams
from fwds_sim.wire import cdr
from fwds_sim.wire.car_state import CarState, front_speed
from fwds_sim.wire.contract import ODOMETRY_TYPE, WORLD_FRAME, base_frame
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.joints import require_finite
from fwds_sim.wire.kit import MessageKit, header_message
from fwds_sim.wire.time import from_time

if TYPE_CHECKING:
    from fwds_sim.wire.joint_states import JointReading

_QUATERNION_TOLERANCE = 1e-6

Odometry = Any
"""A ``nav_msgs/Odometry`` of either message library, read by field name."""


def odometry_numbers(robot: RobotParams, state: CarState) -> tuple[float, ...]:
    """Position x, y; the planar quaternion's z, w; the front point's body-frame velocity
    x, y and the yaw rate."""
    p = state.posture
    theta, phi = float(p.theta), float(p.phi)
    speed = front_speed(robot, state.command, phi, state.jammed)
    return (float(p.x), float(p.y), math.sin(0.5 * theta), math.cos(0.5 * theta),
            speed * math.cos(phi), speed * math.sin(phi), speed * math.sin(phi) / robot.wheelbase)


def odometry_message(kit: MessageKit, name: str, robot: RobotParams, stamp_ns: int,
                     state: CarState) -> Any:
    """The message of car ``name`` at ``state``, built with ``kit``."""
    make = kit.make
    x, y, qz, qw, vx, vy, yaw_rate = odometry_numbers(robot, state)
    pose = make("geometry_msgs/msg/Pose",
                position=make("geometry_msgs/msg/Point", x=x, y=y),
                orientation=make("geometry_msgs/msg/Quaternion", z=qz, w=qw))
    twist = make("geometry_msgs/msg/Twist",
                 linear=make("geometry_msgs/msg/Vector3", x=vx, y=vy),
                 angular=make("geometry_msgs/msg/Vector3", z=yaw_rate))
    return make(ODOMETRY_TYPE, header=header_message(kit, stamp_ns, WORLD_FRAME),
                child_frame_id=base_frame(name),
                pose=make("geometry_msgs/msg/PoseWithCovariance", pose=pose),
                twist=make("geometry_msgs/msg/TwistWithCovariance", twist=twist))


# --- its bytes --------------------------------------------------------------------------------


@cache
def odometry_layout(robot_name: str) -> cdr.Layout:
    """The topic's layout (frames ``world`` and ``<robot>/base_link``)."""
    return cdr.odometry_layout(WORLD_FRAME, base_frame(robot_name))


@cache
def _writer(robot_name: str) -> cdr.Stencil:
    # Where odometry_numbers go, in its order.
    return cdr.Stencil(odometry_layout(robot_name), [
        ("position", 0), ("position", 1), ("orientation", 2), ("orientation", 3),
        ("linear", 0), ("linear", 1), ("angular", 2)])


def odometry_cdr(name: str, robot: RobotParams, stamp_ns: int, state: CarState) -> bytes:
    """:func:`odometry_message`, serialized."""
    return _writer(name).pack(stamp_ns, odometry_numbers(robot, state))


def odometry_payloads(name: str, robot: RobotParams, stamps: IntArray, posture: Posture,
                      speed: FloatArray) -> list[bytes]:
    """A whole topic: :func:`odometry_cdr` at each stamp of a car at ``posture`` (arrays)
    with its front point's ``speed`` (m/s, 0 when jammed)."""
    recs = cdr.records(odometry_layout(name), len(stamps))
    cdr.stamp_fields(recs, stamps)
    recs["position"][:, 0], recs["position"][:, 1] = posture.x, posture.y
    recs["orientation"][:, 2] = cdr.exactly(math.sin, 0.5 * posture.theta)
    recs["orientation"][:, 3] = cdr.exactly(math.cos, 0.5 * posture.theta)
    sin_phi = cdr.exactly(math.sin, posture.phi)
    recs["linear"][:, 0] = speed * cdr.exactly(math.cos, posture.phi)
    recs["linear"][:, 1] = speed * sin_phi
    recs["angular"][:, 2] = speed * sin_phi / robot.wheelbase
    return cdr.pack(recs)


# --- reading it -------------------------------------------------------------------------------


def yaw_of(q: Any) -> float:
    """The heading (rad, in (-2 pi, 2 pi]) of a planar quaternion ``(0, 0, sin t/2, cos t/2)``.

    ``2 atan2(z, w)`` is exact to 1 ulp of the heading (``atan2(2wz, 1 - 2z^2)`` loses one
    more bit) and keeps a heading the writer did not wrap."""
    return planar_yaw(q.z, q.w)


def planar_yaw(z: float, w: float) -> float:
    """:func:`yaw_of` from the quaternion's ``z`` and ``w``."""
    return 2.0 * math.atan2(z, w)


@dataclass(frozen=True)
class OdomReading:
    """A parsed odometry message: stamp (ns), front point (m), heading ``theta`` (rad, from the
    quaternion, in (-2 pi, 2 pi]) and the body-frame twist (m/s, m/s, rad/s)."""

    stamp_ns: int
    x: float
    y: float
    theta: float
    vx: float
    vy: float
    yaw_rate: float


def odometry_reading(stamp_ns: int, values: Sequence[float]) -> OdomReading:
    """Check and read an odometry's numbers ``(x, y, qx, qy, qz, qw, vx, vy, yaw rate)``."""
    require_finite("odometry", values)
    x, y, qx, qy, qz, qw, vx, vy, yaw_rate = values
    if abs(qx) + abs(qy) > _QUATERNION_TOLERANCE or abs(
            math.hypot(qz, qw) - 1.0) > _QUATERNION_TOLERANCE:
        raise BadMessageError(RejectReason.MALFORMED,
                              f"orientation ({qx}, {qy}, {qz}, {qw}) is not a planar unit "
                              "quaternion")
    return OdomReading(stamp_ns, x, y, planar_yaw(qz, qw), vx, vy, yaw_rate)


def parse_odometry(msg: Odometry, name: str) -> OdomReading:
    """Check and read ``/<name>/odom`` (a message object of either library)."""
    if msg.header.frame_id != WORLD_FRAME or msg.child_frame_id != base_frame(name):
        raise BadMessageError(RejectReason.WRONG_FRAME,
                              f"frames {msg.header.frame_id!r} -> {msg.child_frame_id!r}, expected "
                              f"{WORLD_FRAME!r} -> {base_frame(name)!r}")
    pose, twist = msg.pose.pose, msg.twist.twist
    q = pose.orientation
    return odometry_reading(from_time(msg.header.stamp), (
        pose.position.x, pose.position.y, q.x, q.y, q.z, q.w, twist.linear.x, twist.linear.y,
        twist.angular.z))


@cache
def _reader(robot_name: str) -> cdr.Stencil:
    # (x, y, qx, qy, qz, qw, vx, vy, yaw rate), as odometry_reading takes them.
    return cdr.Stencil(odometry_layout(robot_name), [
        ("position", 0), ("position", 1), *(("orientation", i) for i in range(4)),
        ("linear", 0), ("linear", 1), ("angular", 2)])


def read_odometry(raw: bytes, name: str) -> OdomReading | None:
    """:func:`parse_odometry` straight from the bytes of a message of the topic's layout;
    None for another layout (the caller reads it the per-message way: odometry of the wrong
    frames is another layout, which that way refuses with its reason)."""
    found = _reader(name).unpack(raw)
    return None if found is None else odometry_reading(found[0], found[1])


def odometry_columns(recs: cdr.Records) -> tuple[IntArray, FloatArray]:
    """A whole topic's records (of any frames' layout) as stamps (ns) and the columns
    ``(x, y, yaw, v_x, v_y, yaw rate)``, as :func:`parse_odometry` reads each."""
    q = recs["orientation"]
    yaw = 2.0 * cdr.exactly(math.atan2, q[:, 2], q[:, 3])
    position, linear = recs["position"], recs["linear"]
    return cdr.stamps(recs), np.column_stack((position[:, 0], position[:, 1], yaw,
                                              linear[:, 0], linear[:, 1], recs["angular"][:, 2]))


def car_posture(odom: OdomReading, joints: JointReading) -> Posture:
    """A car's posture from its odometry and joint states (of the same stamp): the front point
    and heading of the one, the steering angle of the other."""
    return Posture.of(odom.x, odom.y, odom.theta, joints.phi)
