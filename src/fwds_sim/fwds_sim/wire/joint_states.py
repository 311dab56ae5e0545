"""``/<robot>/joint_states``: a car's ``sensor_msgs/JointState`` (docs/dds_stack.md, "Topics").

``front_steer`` (position phi, velocity omega) and the drive wheel (``front_wheel`` of an FWDS
car, ``rear_wheel`` of a conventional one: its angle and ``nu / r``), no frame; rad and
rad/s, stamps in integer nanoseconds.

The message's one home: its numbers, the message built over a kit, its layout and bytes one
message at a time or a whole topic at once, its checks and reading from a message object or
straight from its bytes, and a whole topic read back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.state import ModelKind, RobotParams
from fwds_sim.wire import cdr
from fwds_sim.wire.car_state import CarState
from fwds_sim.wire.contract import DRIVE_JOINTS, JOINT_STATE_TYPE, STEER_JOINT
from fwds_sim.wire.joints import (
    DRIVE_JOINT_NAMES,
    JointState,
    drive_joint,
    joint_values,
    require_finite,
    require_steer,
)
from fwds_sim.wire.kit import MessageKit, header_message
from fwds_sim.wire.time import from_time


def joint_numbers(robot: RobotParams, state: CarState) -> tuple[float, ...]:
    """Positions (phi, wheel angle), velocities (omega, nu / r)."""
    return (float(state.posture.phi), state.wheel_angle, float(state.command.omega),
            float(state.command.nu) / robot.wheel_radius)


def joint_states_message(kit: MessageKit, robot: RobotParams, stamp_ns: int,
                         state: CarState) -> Any:
    """The message of a car at ``state``, built with ``kit``."""
    phi, wheel_angle, omega, wheel_rate = joint_numbers(robot, state)
    return kit.make(JOINT_STATE_TYPE, header=header_message(kit, stamp_ns),
                    name=[STEER_JOINT, DRIVE_JOINTS[robot.model]],
                    position=[phi, wheel_angle], velocity=[omega, wheel_rate])


# --- its bytes --------------------------------------------------------------------------------


@cache
def joint_states_layout(model: ModelKind) -> cdr.Layout:
    """The topic's layout: the steering joint, then the drive wheel; positions and
    velocities."""
    return cdr.joint_state_layout("", [STEER_JOINT, DRIVE_JOINTS[model]], 2, 2, 0)


@cache
def _writer(model: ModelKind) -> cdr.Stencil:
    return cdr.Stencil(joint_states_layout(model), [("position", 0), ("position", 1),
                                                    ("velocity", 0), ("velocity", 1)])


def joint_states_cdr(robot: RobotParams, stamp_ns: int, state: CarState) -> bytes:
    """:func:`joint_states_message`, serialized."""
    return _writer(robot.model).pack(stamp_ns, joint_numbers(robot, state))


def joint_states_payloads(robot: RobotParams, stamps: IntArray, phi: FloatArray,
                          wheel_angle: FloatArray, nu: FloatArray, omega: FloatArray
                          ) -> list[bytes]:
    """A whole topic: :func:`joint_states_cdr` at each stamp (arrays of each number)."""
    recs = cdr.records(joint_states_layout(robot.model), len(stamps))
    cdr.stamp_fields(recs, stamps)
    recs["position"][:, 0], recs["position"][:, 1] = phi, wheel_angle
    recs["velocity"][:, 0], recs["velocity"][:, 1] = omega, nu / robot.wheel_radius
    return cdr.pack(recs)


# --- reading it -------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointReading:
    """Parsed joint states: stamp (ns), steering angle and rate, drive wheel angle and rate."""

    stamp_ns: int
    phi: float
    omega: float
    wheel_angle: float
    wheel_rate: float


def joint_reading(stamp_ns: int, phi: float, omega: float, wheel_angle: float,
                  wheel_rate: float) -> JointReading:
    """Check and read joint states' numbers."""
    require_finite("joint values", (phi, wheel_angle, omega, wheel_rate))
    require_steer(phi)
    return JointReading(stamp_ns, phi, omega, wheel_angle, wheel_rate)


def parse_joint_states(msg: JointState, model: ModelKind | None) -> JointReading:
    """Check and read the joint states of a car of ``model`` (``None``: either)."""
    (phi, wheel_angle), (omega, wheel_rate) = joint_values(
        msg, (STEER_JOINT, drive_joint(msg, model)), positions=True)
    return joint_reading(from_time(msg.header.stamp), phi, omega, wheel_angle, wheel_rate)


@cache
def _reader(model: ModelKind) -> cdr.Stencil:
    # The steering joint then the drive wheel: (phi, omega, wheel angle, wheel rate).
    return cdr.Stencil(joint_states_layout(model), [("position", 0), ("velocity", 0),
                                                    ("position", 1), ("velocity", 1)])


def read_joint_states(raw: bytes, model: ModelKind | None) -> JointReading | None:
    """:func:`parse_joint_states` straight from the bytes of a message of the topic's layout
    (``model``: None for either); None for another layout."""
    for each in ModelKind if model is None else (model,):
        found = _reader(each).unpack(raw)
        if found is not None:
            stamp_ns, (phi, omega, wheel_angle, wheel_rate) = found
            return joint_reading(stamp_ns, phi, omega, wheel_angle, wheel_rate)
    return None


def joint_states_columns(names: tuple[str, ...], recs: cdr.Records
                         ) -> tuple[IntArray, FloatArray]:
    """A whole topic's records (of a layout with joints ``names``) as stamps (ns) and the
    columns ``(phi, held wheel rate)`` (nan without a drive joint); ``ValueError`` without
    the steering joint."""
    steer = names.index(STEER_JOINT)
    drive = next((i for i, name in enumerate(names) if name in DRIVE_JOINT_NAMES), None)
    held = (np.full(len(recs), math.nan) if drive is None
            else np.asarray(recs["velocity"][:, drive], dtype=np.float64))
    return cdr.stamps(recs), np.column_stack((recs["position"][:, steer], held))
