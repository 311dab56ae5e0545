"""Builders of the topic contract's messages (docs/dds_stack.md, "Topics"), over a message kit.

One message-building path for everything that publishes or records: the nodes publish these
messages built with rclpy's kit and the batch bag writer serializes the same ones built with
rosbags' kit (:mod:`fwds_sim.wire.kit`), so a batch bag and a live recording cannot drift
apart. Names, frames, joints and keys come from :mod:`fwds_sim.wire.contract`; units are SI,
angles in radians, stamps integer nanoseconds (:mod:`fwds_sim.wire.time`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import DriveInput, Posture, RobotParams
from fwds_sim.wire.contract import (
    CLOCK_TYPE,
    DIAGNOSTIC_ARRAY_TYPE,
    DRIVE_JOINTS,
    JOINT_STATE_TYPE,
    ODOMETRY_TYPE,
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    base_frame,
)
from fwds_sim.wire.kit import MessageKit
from fwds_sim.wire.status import (
    CarStatus,
    ControllerStatus,
    DriverStatus,
    StatusFields,
    car_fields,
    controller_fields,
    driver_fields,
)
from fwds_sim.wire.time import stamp_parts


@dataclass(frozen=True)
class CarState:
    """What a car reports at one instant (scalar fields).

    ``command`` is the input it holds (zero-order hold, after limits) and ``jammed`` whether it
    is jammed under it; together they give the front point's velocity. ``wheel_angle`` (rad) is
    the drive wheel's integrated angle.
    """

    posture: Posture
    command: DriveInput
    jammed: bool
    wheel_angle: float


def front_speed(robot: RobotParams, command: DriveInput, phi: float, jammed: bool) -> float:
    """Front-point speed ``V`` (m/s) under ``command`` at steering ``phi``; 0 when jammed (the
    body does not move, eq. (2) with the jam of integrate.advance)."""
    if jammed:
        return 0.0
    return float(MODELS[robot.model].front_speed(command.nu, np.asarray(phi)))


def odometry_numbers(robot: RobotParams, state: CarState) -> tuple[float, ...]:
    """The numbers of :meth:`Encoder.odometry`: position x, y; the planar quaternion's z, w;
    the front point's body-frame velocity x, y and the yaw rate (eq. (4); eq. (2) moved to the
    front point)."""
    p = state.posture
    theta, phi = float(p.theta), float(p.phi)
    speed = front_speed(robot, state.command, phi, state.jammed)
    return (float(p.x), float(p.y), math.sin(0.5 * theta), math.cos(0.5 * theta),
            speed * math.cos(phi), speed * math.sin(phi), speed * math.sin(phi) / robot.wheelbase)


def joint_numbers(robot: RobotParams, state: CarState) -> tuple[float, ...]:
    """The numbers of :meth:`Encoder.joint_states`: positions (phi, wheel angle), velocities
    (omega, nu / r)."""
    return (float(state.posture.phi), state.wheel_angle, float(state.command.omega),
            float(state.command.nu) / robot.wheel_radius)


def command_numbers(robot: RobotParams, command: DriveInput) -> tuple[float, ...]:
    """The velocities of :meth:`Encoder.cmd_drive`: nu / r, omega."""
    return float(command.nu) / robot.wheel_radius, float(command.omega)


def posture_numbers(robot: RobotParams, motion: LeaderMotion, command: DriveInput,
                    wheel_angle: float) -> tuple[float, ...]:
    """The numbers of :meth:`Encoder.leader_posture`: positions (x, y, theta, phi, wheel
    angle), velocities (V cos psi, V sin psi, theta', omega, nu / r)."""
    p = motion.posture
    x, y, theta, phi = float(p.x), float(p.y), float(p.theta), float(p.phi)
    speed, psi = float(motion.speed), theta + phi
    return (x, y, theta, phi, wheel_angle, speed * math.cos(psi), speed * math.sin(psi),
            speed * math.sin(phi) / robot.wheelbase, float(motion.omega),
            float(command.nu) / robot.wheel_radius)


class Encoder:
    """The contract's messages, built with ``kit``'s message library."""

    def __init__(self, kit: MessageKit) -> None:
        self.kit = kit

    def time(self, stamp_ns: int) -> Any:
        """``builtin_interfaces/Time`` of integer nanoseconds."""
        sec, nanosec = stamp_parts(stamp_ns)
        return self.kit.make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)

    def header(self, stamp_ns: int, frame_id: str = "") -> Any:
        """``std_msgs/Header``."""
        return self.kit.make("std_msgs/msg/Header", stamp=self.time(stamp_ns), frame_id=frame_id)

    def clock(self, stamp_ns: int) -> Any:
        """``/clock`` at ``stamp_ns``."""
        return self.kit.make(CLOCK_TYPE, clock=self.time(stamp_ns))

    def odometry(self, name: str, robot: RobotParams, stamp_ns: int, state: CarState) -> Any:
        """``/<name>/odom``: pose = front point and yaw; body-frame twist of the front point
        ``(V cos phi, V sin phi)`` and ``theta' = V sin phi / d`` (eq. (4); eq. (2) moved to
        the front point)."""
        make = self.kit.make
        x, y, qz, qw, vx, vy, yaw_rate = odometry_numbers(robot, state)
        pose = make("geometry_msgs/msg/Pose",
                    position=make("geometry_msgs/msg/Point", x=x, y=y),
                    orientation=make("geometry_msgs/msg/Quaternion", z=qz, w=qw))
        twist = make("geometry_msgs/msg/Twist",
                     linear=make("geometry_msgs/msg/Vector3", x=vx, y=vy),
                     angular=make("geometry_msgs/msg/Vector3", z=yaw_rate))
        return make(ODOMETRY_TYPE, header=self.header(stamp_ns, WORLD_FRAME),
                    child_frame_id=base_frame(name),
                    pose=make("geometry_msgs/msg/PoseWithCovariance", pose=pose),
                    twist=make("geometry_msgs/msg/TwistWithCovariance", twist=twist))

    def joint_states(self, robot: RobotParams, stamp_ns: int, state: CarState) -> Any:
        """``/<robot>/joint_states``: ``front_steer`` (phi, omega) and the drive wheel (angle,
        nu / r)."""
        phi, wheel_angle, omega, wheel_rate = joint_numbers(robot, state)
        return self.kit.make(
            JOINT_STATE_TYPE, header=self.header(stamp_ns),
            name=[STEER_JOINT, DRIVE_JOINTS[robot.model]],
            position=[phi, wheel_angle], velocity=[omega, wheel_rate])

    def cmd_drive(self, robot: RobotParams, stamp_ns: int, command: DriveInput) -> Any:
        """``/<robot>/cmd_drive``: drive wheel rate ``nu / r`` and steering rate ``omega``
        (rad/s), stamped with the state time it answers."""
        return self.kit.make(
            JOINT_STATE_TYPE, header=self.header(stamp_ns),
            name=[DRIVE_JOINTS[robot.model], STEER_JOINT],
            velocity=list(command_numbers(robot, command)))

    def leader_posture(self, robot: RobotParams, stamp_ns: int, motion: LeaderMotion,
                       command: DriveInput, wheel_angle: float) -> Any:
        """``/formation/leader_posture``: positions ``(x, y, theta, phi, wheel angle)``,
        velocities ``(V cos psi, V sin psi, theta', omega, nu / r)`` with ``psi = theta + phi``
        and ``V`` the front point's speed under the applied ``command`` (0 when jammed)."""
        numbers = posture_numbers(robot, motion, command, wheel_angle)
        return self.kit.make(
            JOINT_STATE_TYPE, header=self.header(stamp_ns),
            name=[*POSTURE_JOINTS, STEER_JOINT, DRIVE_JOINTS[robot.model]],
            position=list(numbers[:5]), velocity=list(numbers[5:]))

    def diagnostic_status(self, fields: StatusFields) -> Any:
        """``diagnostic_msgs/DiagnosticStatus`` of plain status fields."""
        make = self.kit.make
        return make("diagnostic_msgs/msg/DiagnosticStatus", level=fields.level,
                    name=fields.name, message=fields.message, hardware_id=fields.hardware_id,
                    values=[make("diagnostic_msgs/msg/KeyValue", key=k, value=v)
                            for k, v in fields.values])

    def controller_status(self, status: ControllerStatus) -> Any:
        """A follower controller's ``DiagnosticStatus``."""
        return self.diagnostic_status(controller_fields(status))

    def car_status(self, status: CarStatus) -> Any:
        """A simulated car's ``DiagnosticStatus``."""
        return self.diagnostic_status(car_fields(status))

    def driver_status(self, status: DriverStatus) -> Any:
        """The leader driver's ``DiagnosticStatus``."""
        return self.diagnostic_status(driver_fields(status))

    def diagnostic_array(self, stamp_ns: int, statuses: Sequence[Any]) -> Any:
        """One ``/diagnostics`` message."""
        return self.kit.make(DIAGNOSTIC_ARRAY_TYPE, header=self.header(stamp_ns),
                             status=list(statuses))
