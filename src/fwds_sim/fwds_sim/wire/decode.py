"""Readers of the topic contract's messages: check what a node must not act on, and read it.

They work on rclpy's and rosbags' message objects alike (fields are read by name), so the
nodes, the bag analysis and ``fwds recontrol`` read messages one way; the ``*_reading``
functions are the checks and readings on the numbers alone, which
:mod:`fwds_sim.wire.decode_cdr` shares for messages read straight from their CDR. A check that
fails
raises :class:`~fwds_sim.wire.errors.BadMessageError` with a
:class:`~fwds_sim.wire.errors.RejectReason`: a value that is not finite, a wrong frame, a
missing joint, arrays that do not match the joint names, an orientation that is not a planar
unit quaternion, a steering angle past 90 deg. Stamp checks depend on the node's mode and are
the node plumbing's (:mod:`fwds_sim.ros.inputs`). Units are SI, angles in radians, stamps in
integer nanoseconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from fwds_sim.wire.contract import (
    DRIVE_JOINTS,
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    base_frame,
)
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.time import from_time

MAX_STEER_MAGNITUDE = 0.5 * math.pi
"""No steering angle past 90 deg is physical (|phi| = pi/2 is the FWDS car's limit)."""
_QUATERNION_TOLERANCE = 1e-6
DRIVE_JOINT_NAMES = frozenset(DRIVE_JOINTS.values())
"""The drive joints of every model."""
_MODEL_OF_DRIVE_JOINT = {joint: model for model, joint in DRIVE_JOINTS.items()}

# Message objects of either library, read by field name.
Odometry = Any
JointState = Any
Quaternion = Any


def yaw_of(q: Quaternion) -> float:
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


@dataclass(frozen=True)
class JointReading:
    """Parsed joint states: stamp (ns), steering angle and rate, drive wheel angle and rate."""

    stamp_ns: int
    phi: float
    omega: float
    wheel_angle: float
    wheel_rate: float


def car_posture(odom: OdomReading, joints: JointReading) -> Posture:
    """A car's posture from its odometry and joint states (of the same stamp)."""
    return Posture.of(odom.x, odom.y, odom.theta, joints.phi)


def _require_finite(what: str, values: Sequence[float]) -> None:
    if not all(math.isfinite(v) for v in values):
        raise BadMessageError(RejectReason.NOT_FINITE, f"{what}: {list(values)}")


def _require_steer(phi: float) -> None:
    if abs(phi) > MAX_STEER_MAGNITUDE:
        raise BadMessageError(RejectReason.STEER_RANGE, f"|{STEER_JOINT}| = {abs(phi)!r} > pi/2")


def parse_odometry(msg: Odometry, name: str) -> OdomReading:
    """Check and read ``/<name>/odom``."""
    if msg.header.frame_id != WORLD_FRAME or msg.child_frame_id != base_frame(name):
        raise BadMessageError(RejectReason.WRONG_FRAME,
                              f"frames {msg.header.frame_id!r} -> {msg.child_frame_id!r}, expected "
                              f"{WORLD_FRAME!r} -> {base_frame(name)!r}")
    pose, twist = msg.pose.pose, msg.twist.twist
    q = pose.orientation
    return odometry_reading(from_time(msg.header.stamp), (
        pose.position.x, pose.position.y, q.x, q.y, q.z, q.w, twist.linear.x, twist.linear.y,
        twist.angular.z))


def odometry_reading(stamp_ns: int, values: Sequence[float]) -> OdomReading:
    """Check and read an odometry's numbers ``(x, y, qx, qy, qz, qw, vx, vy, yaw rate)``."""
    _require_finite("odometry", values)
    x, y, qx, qy, qz, qw, vx, vy, yaw_rate = values
    if abs(qx) + abs(qy) > _QUATERNION_TOLERANCE or abs(
            math.hypot(qz, qw) - 1.0) > _QUATERNION_TOLERANCE:
        raise BadMessageError(RejectReason.MALFORMED,
                              f"orientation ({qx}, {qy}, {qz}, {qw}) is not a planar unit "
                              "quaternion")
    return OdomReading(stamp_ns, x, y, planar_yaw(qz, qw), vx, vy, yaw_rate)


def _joint_values(msg: JointState, wanted: Sequence[str], positions: bool
                  ) -> tuple[list[float], list[float]]:
    """The (positions, velocities) of the ``wanted`` joints, checked for presence and length
    (the ``*_reading`` functions check the numbers)."""
    names = list(msg.name)
    missing = [n for n in wanted if n not in names]
    if missing:
        raise BadMessageError(RejectReason.MISSING_JOINT, f"no {missing} among {names}")
    if len(msg.velocity) != len(names) or (positions and len(msg.position) != len(names)):
        raise BadMessageError(RejectReason.MALFORMED,
                              f"{len(names)} names, {len(msg.position)} positions, "
                              f"{len(msg.velocity)} velocities")
    index = [names.index(n) for n in wanted]
    position = [float(msg.position[i]) for i in index] if positions else []
    velocity = [float(msg.velocity[i]) for i in index]
    return position, velocity


def _drive_joint(msg: JointState, model: ModelKind | None) -> str:
    """The drive joint of ``model``, or (``None``) whichever drive joint ``msg`` names."""
    if model is not None:
        return DRIVE_JOINTS[model]
    found = next((str(n) for n in msg.name if n in DRIVE_JOINT_NAMES), None)
    if found is None:
        raise BadMessageError(RejectReason.MISSING_JOINT,
                              f"no drive joint {sorted(DRIVE_JOINT_NAMES)} among {list(msg.name)}")
    return found


def parse_joint_states(msg: JointState, model: ModelKind | None) -> JointReading:
    """Check and read ``/<robot>/joint_states`` of a car of ``model`` (``None``: either)."""
    (phi, wheel_angle), (omega, wheel_rate) = _joint_values(
        msg, (STEER_JOINT, _drive_joint(msg, model)), positions=True)
    return joint_reading(from_time(msg.header.stamp), phi, omega, wheel_angle, wheel_rate)


def joint_reading(stamp_ns: int, phi: float, omega: float, wheel_angle: float,
                  wheel_rate: float) -> JointReading:
    """Check and read joint states' numbers."""
    _require_finite("joint values", (phi, wheel_angle, omega, wheel_rate))
    _require_steer(phi)
    return JointReading(stamp_ns, phi, omega, wheel_angle, wheel_rate)


@dataclass(frozen=True)
class CommandReading:
    """A parsed drive command: the stamp (ns) of the state it answers, and the input."""

    stamp_ns: int
    command: DriveInput


def parse_cmd_drive(msg: JointState, robot: RobotParams) -> CommandReading:
    """Check and read ``/<robot>/cmd_drive``: ``nu = wheel rate * r``."""
    _, (wheel_rate, omega) = _joint_values(msg, (DRIVE_JOINTS[robot.model], STEER_JOINT),
                                           positions=False)
    return command_reading(from_time(msg.header.stamp), wheel_rate, omega, robot)


def command_reading(stamp_ns: int, wheel_rate: float, omega: float,
                    robot: RobotParams) -> CommandReading:
    """Check and read a command's numbers: ``nu = wheel rate * r``."""
    _require_finite("joint values", (wheel_rate, omega))
    return CommandReading(stamp_ns, DriveInput.of(wheel_rate * robot.wheel_radius, omega))




# --- the leader's posture ---------------------------------------------------------------------

@dataclass(frozen=True)
class PostureReading:
    """A parsed leader posture: stamp (ns), what followers know of the leader, and its drive
    wheel's angle (rad) and rate (rad/s)."""

    stamp_ns: int
    motion: LeaderMotion
    wheel_angle: float
    wheel_rate: float


def parse_leader_posture(msg: JointState, wheelbase: float) -> PostureReading:
    """Check and read the leader's posture; ``wheelbase`` (m) is the leader's.

    The front-point speed is the path velocity projected on ``psi = theta + phi`` (signed, and
    0 for a jammed leader), exact to rounding.
    """
    drive_joint = _drive_joint(msg, None)
    position, velocity = _joint_values(
        msg, (*POSTURE_JOINTS, STEER_JOINT, drive_joint), positions=True)
    return posture_reading(from_time(msg.header.stamp), position, velocity, wheelbase,
                           _MODEL_OF_DRIVE_JOINT[drive_joint])


def posture_reading(stamp_ns: int, position: Sequence[float], velocity: Sequence[float],
                    wheelbase: float, model: ModelKind) -> PostureReading:
    """Check and read a leader posture's numbers: the positions and velocities of the
    planar joints, the steering joint and ``model``'s drive wheel, in that order."""
    _require_finite("joint values", (*position, *velocity))
    x, y, theta, phi, wheel_angle = position
    vx, vy, _, omega, wheel_rate = velocity
    _require_steer(phi)
    psi = theta + phi
    speed = vx * math.cos(psi) + vy * math.sin(psi)
    motion = LeaderMotion(Posture.of(x, y, theta, phi), np.asarray(speed, dtype=np.float64),
                          np.asarray(omega, dtype=np.float64), wheelbase, model)
    return PostureReading(stamp_ns, motion, wheel_angle, wheel_rate)




def parse_clock(msg: Any) -> int:
    """The sim time of a ``/clock`` message (ns)."""
    return from_time(msg.clock)
