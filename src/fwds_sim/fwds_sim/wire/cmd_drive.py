"""``/<robot>/cmd_drive``: a drive command as ``sensor_msgs/JointState`` (docs/dds_stack.md,
"Topics").

Velocities only: the drive wheel's ``nu / r`` and the steering rate ``omega`` (rad/s), stamped
with the state time it answers; no frame.

The message's one home: its numbers, the message built over a kit, its layout and bytes one
message at a time or a whole topic at once, its checks and reading from a message object or
straight from its bytes, and a whole topic read back.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np

from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.state import DriveInput, ModelKind, RobotParams
from fwds_sim.wire import cdr
from fwds_sim.wire.contract import DRIVE_JOINTS, JOINT_STATE_TYPE, STEER_JOINT
from fwds_sim.wire.joints import DRIVE_JOINT_NAMES, JointState, joint_values, require_finite
from fwds_sim.wire.kit import MessageKit, header_message
from fwds_sim.wire.time import from_time


def command_numbers(robot: RobotParams, command: DriveInput) -> tuple[float, ...]:
    """The velocities: nu / r, omega."""
    return float(command.nu) / robot.wheel_radius, float(command.omega)


def cmd_drive_message(kit: MessageKit, robot: RobotParams, stamp_ns: int,
                      command: DriveInput) -> Any:
    """The command answering the state stamped ``stamp_ns``, built with ``kit``."""
    return kit.make(JOINT_STATE_TYPE, header=header_message(kit, stamp_ns),
                    name=[DRIVE_JOINTS[robot.model], STEER_JOINT],
                    velocity=list(command_numbers(robot, command)))


# --- its bytes --------------------------------------------------------------------------------


@cache
def cmd_drive_layout(model: ModelKind) -> cdr.Layout:
    """The topic's layout: the drive wheel, then the steering joint; velocities only."""
    return cdr.joint_state_layout("", [DRIVE_JOINTS[model], STEER_JOINT], 0, 2, 0)


@cache
def command_stencil(model: ModelKind) -> cdr.Stencil:
    """The command's numbers: the wheel rate, then the steering rate."""
    return cdr.Stencil(cmd_drive_layout(model), [("velocity", 0), ("velocity", 1)])


def cmd_drive_cdr(robot: RobotParams, stamp_ns: int, command: DriveInput) -> bytes:
    """:func:`cmd_drive_message`, serialized."""
    return command_stencil(robot.model).pack(stamp_ns, command_numbers(robot, command))


def cmd_drive_payloads(robot: RobotParams, stamps: IntArray, nu: FloatArray,
                       omega: FloatArray) -> list[bytes]:
    """A whole topic: :func:`cmd_drive_cdr` at each stamp (arrays of ``nu`` and ``omega``)."""
    recs = cdr.records(cmd_drive_layout(robot.model), len(stamps))
    cdr.stamp_fields(recs, stamps)
    recs["velocity"][:, 0], recs["velocity"][:, 1] = nu / robot.wheel_radius, omega
    return cdr.pack(recs)


# --- reading it -------------------------------------------------------------------------------


@dataclass(frozen=True)
class CommandReading:
    """A parsed drive command: the stamp (ns) of the state it answers, and the input."""

    stamp_ns: int
    command: DriveInput


def command_reading(stamp_ns: int, wheel_rate: float, omega: float,
                    robot: RobotParams) -> CommandReading:
    """Check and read a command's numbers: ``nu = wheel rate * r``."""
    require_finite("joint values", (wheel_rate, omega))
    return CommandReading(stamp_ns, DriveInput.of(wheel_rate * robot.wheel_radius, omega))


def parse_cmd_drive(msg: JointState, robot: RobotParams) -> CommandReading:
    """Check and read a command to ``robot`` (a message object of either library)."""
    _, (wheel_rate, omega) = joint_values(msg, (DRIVE_JOINTS[robot.model], STEER_JOINT),
                                          positions=False)
    return command_reading(from_time(msg.header.stamp), wheel_rate, omega, robot)


def read_cmd_drive(raw: bytes, robot: RobotParams) -> CommandReading | None:
    """:func:`parse_cmd_drive` straight from the bytes of a message of the topic's layout;
    None for another layout."""
    found = command_stencil(robot.model).unpack(raw)
    if found is None:
        return None
    stamp_ns, (wheel_rate, omega) = found
    return command_reading(stamp_ns, wheel_rate, omega, robot)


def cmd_drive_columns(names: tuple[str, ...], recs: cdr.Records
                      ) -> tuple[IntArray, FloatArray]:
    """A whole topic's records (of a layout with joints ``names``) as stamps (ns) and the
    columns ``(wheel rate, omega)``; ``ValueError`` without a drive or the steering joint."""
    steer = names.index(STEER_JOINT)
    drive = next((i for i, name in enumerate(names) if name in DRIVE_JOINT_NAMES), None)
    if drive is None:
        msg = f"no drive joint ({sorted(DRIVE_JOINT_NAMES)}) among {list(names)}"
        raise ValueError(msg)
    return cdr.stamps(recs), np.column_stack((recs["velocity"][:, drive],
                                              recs["velocity"][:, steer]))
