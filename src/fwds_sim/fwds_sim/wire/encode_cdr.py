"""The contract's fixed-layout messages: their layouts (the batch bag writer packs whole
topics of them), and each message and the statuses written straight to CDR, one message
at a time, for the nodes to publish serialized: building an rclpy
message and serializing it cost about 95 us for an odometry, its bytes written into a
template about 1-2 us.

The numbers are :mod:`fwds_sim.wire.encode`'s (the same functions compute them for both
paths), the layouts :mod:`fwds_sim.wire.cdr`'s, so the bytes are those rclpy serializes the
:class:`~fwds_sim.wire.encode.Encoder`'s messages to, but for the alignment padding rclpy
leaves uninitialised (tested), and the batch bag writer's.
"""

from __future__ import annotations

from functools import cache

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, ModelKind, RobotParams
from fwds_sim.wire import cdr
from fwds_sim.wire.contract import (
    DRIVE_JOINTS,
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    base_frame,
)
from fwds_sim.wire.encode import (
    CarState,
    command_numbers,
    joint_numbers,
    odometry_numbers,
    posture_numbers,
)


@cache
def odometry_layout(robot_name: str) -> cdr.Layout:
    """The layout of ``/<robot>/odom`` (frames ``world`` and ``<robot>/base_link``)."""
    return cdr.odometry_layout(WORLD_FRAME, base_frame(robot_name))


@cache
def joint_states_layout(model: ModelKind) -> cdr.Layout:
    """The layout of ``/<robot>/joint_states``: the steering joint, then the drive wheel;
    positions and velocities."""
    return cdr.joint_state_layout("", [STEER_JOINT, DRIVE_JOINTS[model]], 2, 2, 0)


@cache
def cmd_drive_layout(model: ModelKind) -> cdr.Layout:
    """The layout of ``/<robot>/cmd_drive``: the drive wheel, then the steering joint;
    velocities only."""
    return cdr.joint_state_layout("", [DRIVE_JOINTS[model], STEER_JOINT], 0, 2, 0)


@cache
def leader_posture_layout(model: ModelKind) -> cdr.Layout:
    """The layout of ``/formation/leader_posture``: the planar joints, the steering joint and
    the drive wheel; positions and velocities."""
    return cdr.joint_state_layout("", [*POSTURE_JOINTS, STEER_JOINT, DRIVE_JOINTS[model]], 5,
                                  5, 0)


_ODOMETRY_SLOTS = (("position", 0), ("position", 1), ("orientation", 2), ("orientation", 3),
                   ("linear", 0), ("linear", 1), ("angular", 2))
"""Where :func:`~fwds_sim.wire.encode.odometry_numbers` go, in its order."""


@cache
def _odometry(robot_name: str) -> cdr.Stencil:
    return cdr.Stencil(odometry_layout(robot_name), _ODOMETRY_SLOTS)


@cache
def _joints(model: ModelKind) -> cdr.Stencil:
    return cdr.Stencil(joint_states_layout(model), [("position", 0), ("position", 1),
                                                    ("velocity", 0), ("velocity", 1)])


@cache
def command_stencil(model: ModelKind) -> cdr.Stencil:
    """``/<robot>/cmd_drive``'s numbers: the wheel rate, then the steering rate."""
    return cdr.Stencil(cmd_drive_layout(model), [("velocity", 0), ("velocity", 1)])


@cache
def posture_stencil(model: ModelKind) -> cdr.Stencil:
    """The leader posture's numbers: the five positions, then the five velocities."""
    return cdr.Stencil(leader_posture_layout(model), [(field, i)
                                                      for field in ("position", "velocity")
                                                      for i in range(5)])


def odometry_cdr(name: str, robot: RobotParams, stamp_ns: int, state: CarState) -> bytes:
    """:meth:`~fwds_sim.wire.encode.Encoder.odometry`, serialized."""
    return _odometry(name).pack(stamp_ns, odometry_numbers(robot, state))


def joint_states_cdr(robot: RobotParams, stamp_ns: int, state: CarState) -> bytes:
    """:meth:`~fwds_sim.wire.encode.Encoder.joint_states`, serialized."""
    return _joints(robot.model).pack(stamp_ns, joint_numbers(robot, state))


def cmd_drive_cdr(robot: RobotParams, stamp_ns: int, command: DriveInput) -> bytes:
    """:meth:`~fwds_sim.wire.encode.Encoder.cmd_drive`, serialized."""
    return command_stencil(robot.model).pack(stamp_ns, command_numbers(robot, command))


def leader_posture_cdr(robot: RobotParams, stamp_ns: int, motion: LeaderMotion,
                       command: DriveInput, wheel_angle: float) -> bytes:
    """:meth:`~fwds_sim.wire.encode.Encoder.leader_posture`, serialized."""
    return posture_stencil(robot.model).pack(stamp_ns,
                                      posture_numbers(robot, motion, command, wheel_angle))
