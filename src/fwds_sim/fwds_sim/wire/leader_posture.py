"""``/formation/leader_posture``: the leader's broadcast posture as ``sensor_msgs/JointState``
(docs/dds_stack.md, "Topics").

Joints ``world_joint/x``, ``world_joint/y``, ``world_joint/theta``, ``front_steer`` and the
drive wheel; positions ``(x, y, theta, phi, wheel angle)``, velocities ``(V cos psi, V sin psi,
theta', omega, nu / r)`` with ``psi = theta + phi`` and ``V`` the front point's speed under the
applied command (0 when jammed); no frame.

The message's one home: its numbers, the message built over a kit, its layout and bytes one
message at a time or a whole topic at once, and its checks and reading from a message object
or straight from its bytes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from fwds_sim.wire import cdr
from fwds_sim.wire.contract import DRIVE_JOINTS, JOINT_STATE_TYPE, POSTURE_JOINTS, STEER_JOINT
from fwds_sim.wire.joints import (
    MODEL_OF_DRIVE_JOINT,
    JointState,
    drive_joint,
    joint_values,
    require_finite,
    require_steer,
)
from fwds_sim.wire.kit import MessageKit, header_message
from fwds_sim.wire.time import from_time


def posture_numbers(robot: RobotParams, motion: LeaderMotion, command: DriveInput,
                    wheel_angle: float) -> tuple[float, ...]:
    """Positions (x, y, theta, phi, wheel angle), velocities (V cos psi, V sin psi, theta',
    omega, nu / r)."""
    p = motion.posture
    x, y, theta, phi = float(p.x), float(p.y), float(p.theta), float(p.phi)
    speed, psi = float(motion.speed), theta + phi
    return (x, y, theta, phi, wheel_angle, speed * math.cos(psi), speed * math.sin(psi),
            speed * math.sin(phi) / robot.wheelbase, float(motion.omega),
            float(command.nu) / robot.wheel_radius)


def leader_posture_message(kit: MessageKit, robot: RobotParams, stamp_ns: int,
                           motion: LeaderMotion, command: DriveInput, wheel_angle: float
                           ) -> Any:
    """The leader's posture under the applied ``command``, built with ``kit``."""
    numbers = posture_numbers(robot, motion, command, wheel_angle)
    return kit.make(JOINT_STATE_TYPE, header=header_message(kit, stamp_ns),
                    name=[*POSTURE_JOINTS, STEER_JOINT, DRIVE_JOINTS[robot.model]],
                    position=list(numbers[:5]), velocity=list(numbers[5:]))


# --- its bytes --------------------------------------------------------------------------------


@cache
def leader_posture_layout(model: ModelKind) -> cdr.Layout:
    """The topic's layout: the planar joints, the steering joint and the drive wheel;
    positions and velocities."""
    return cdr.joint_state_layout("", [*POSTURE_JOINTS, STEER_JOINT, DRIVE_JOINTS[model]], 5,
                                  5, 0)


@cache
def posture_stencil(model: ModelKind) -> cdr.Stencil:
    """The posture's numbers: the five positions, then the five velocities."""
    return cdr.Stencil(leader_posture_layout(model), [(field, i)
                                                      for field in ("position", "velocity")
                                                      for i in range(5)])


def leader_posture_cdr(robot: RobotParams, stamp_ns: int, motion: LeaderMotion,
                       command: DriveInput, wheel_angle: float) -> bytes:
    """:func:`leader_posture_message`, serialized."""
    return posture_stencil(robot.model).pack(
        stamp_ns, posture_numbers(robot, motion, command, wheel_angle))


def leader_posture_payloads(robot: RobotParams, stamps: IntArray, posture: Posture,
                            wheel_angle: FloatArray, speed: FloatArray, nu: FloatArray,
                            omega: FloatArray) -> list[bytes]:
    """A whole topic: :func:`leader_posture_cdr` at each stamp of a leader at ``posture``
    (arrays) with its front point's ``speed`` (m/s, 0 when jammed) under ``nu``, ``omega``."""
    psi = posture.theta + posture.phi
    recs = cdr.records(leader_posture_layout(robot.model), len(stamps))
    cdr.stamp_fields(recs, stamps)
    position, velocity = recs["position"], recs["velocity"]
    position[:, 0], position[:, 1] = posture.x, posture.y
    position[:, 2], position[:, 3], position[:, 4] = posture.theta, posture.phi, wheel_angle
    velocity[:, 0] = speed * cdr.exactly(math.cos, psi)
    velocity[:, 1] = speed * cdr.exactly(math.sin, psi)
    velocity[:, 2] = speed * cdr.exactly(math.sin, posture.phi) / robot.wheelbase
    velocity[:, 3], velocity[:, 4] = omega, nu / robot.wheel_radius
    return cdr.pack(recs)


# --- reading it -------------------------------------------------------------------------------


@dataclass(frozen=True)
class PostureReading:
    """A parsed leader posture: stamp (ns), what followers know of the leader, and its drive
    wheel's angle (rad) and rate (rad/s)."""

    stamp_ns: int
    motion: LeaderMotion
    wheel_angle: float
    wheel_rate: float


def posture_reading(stamp_ns: int, position: Sequence[float], velocity: Sequence[float],
                    wheelbase: float, model: ModelKind) -> PostureReading:
    """Check and read a leader posture's numbers: the positions and velocities of the
    planar joints, the steering joint and ``model``'s drive wheel, in that order."""
    require_finite("joint values", (*position, *velocity))
    x, y, theta, phi, wheel_angle = position
    vx, vy, _, omega, wheel_rate = velocity
    require_steer(phi)
    psi = theta + phi
    speed = vx * math.cos(psi) + vy * math.sin(psi)
    motion = LeaderMotion(Posture.of(x, y, theta, phi), np.asarray(speed, dtype=np.float64),
                          np.asarray(omega, dtype=np.float64), wheelbase, model)
    return PostureReading(stamp_ns, motion, wheel_angle, wheel_rate)


def parse_leader_posture(msg: JointState, wheelbase: float) -> PostureReading:
    """Check and read the leader's posture; ``wheelbase`` (m) is the leader's.

    The front-point speed is the path velocity projected on ``psi = theta + phi`` (signed, and
    0 for a jammed leader), exact to rounding.
    """
    drive = drive_joint(msg, None)
    position, velocity = joint_values(msg, (*POSTURE_JOINTS, STEER_JOINT, drive),
                                      positions=True)
    return posture_reading(from_time(msg.header.stamp), position, velocity, wheelbase,
                           MODEL_OF_DRIVE_JOINT[drive])


def read_leader_posture(raw: bytes, wheelbase: float) -> PostureReading | None:
    """:func:`parse_leader_posture` straight from the bytes of a message of the topic's
    layout, of a leader of either model; None for another layout."""
    for model in ModelKind:
        found = posture_stencil(model).unpack(raw)
        if found is not None:
            stamp_ns, numbers = found
            return posture_reading(stamp_ns, numbers[:5], numbers[5:], wheelbase, model)
    return None
