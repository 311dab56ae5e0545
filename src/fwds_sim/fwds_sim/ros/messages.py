"""The wire layer bound to rclpy: the contract's encoders building rclpy messages, and the
wire's readers and records, under one name for the nodes (``from fwds_sim.ros import
messages as msgs``).

The readers of the nodes' inputs take an rclpy message or its CDR (a raw subscription's):
CDR of the contract's layout is read in place (each message's module's ``read_*``), any other
deserialized by rclpy and read by field; the same checks and readings either way."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from functools import cache
from typing import Any, TypeVar

from rclpy.serialization import deserialize_message

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, ModelKind, RobotParams
from fwds_sim.wire import cmd_drive as cmd_drive_wire
from fwds_sim.wire import joint_states as joint_states_wire
from fwds_sim.wire import leader_posture as leader_posture_wire
from fwds_sim.wire import odometry as odometry_wire
from fwds_sim.wire.car_state import CarState
from fwds_sim.wire.clock import clock_message, parse_clock
from fwds_sim.wire.cmd_drive import CommandReading, read_cmd_drive
from fwds_sim.wire.contract import JOINT_STATE_TYPE, ODOMETRY_TYPE
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.joint_states import JointReading, read_joint_states
from fwds_sim.wire.kit import stamp_message
from fwds_sim.wire.leader_posture import PostureReading, read_leader_posture
from fwds_sim.wire.markers import (
    BODY_ID,
    TARGET_ID,
    TRAIL_ID,
    TRAIL_LENGTH,
    WHEEL_ID,
    Artist,
    marker_array_cdr,
    robot_colours,
)
from fwds_sim.wire.odometry import OdomReading, car_posture, read_odometry
from fwds_sim.wire.status import (
    CarStatus,
    ControllerStatus,
    DriverStatus,
    car_fields,
    controller_fields,
    diagnostic_array_message,
    diagnostic_status_message,
    driver_fields,
    fields_of,
    parse_car_status,
    parse_diagnostic_array,
)
from fwds_sim.wire.time import from_time, header_stamp_ns, nanoseconds


@cache
def message_class(msgtype: str) -> Any:
    """The rclpy class of ``pkg/msg/Type``; ImportError or AttributeError if not installed."""
    package, _, name = msgtype.rpartition("/")
    return getattr(importlib.import_module(package.replace("/", ".")), name)


@cache
def _octet_fields(msgtype: str) -> frozenset[str]:
    types: dict[str, str] = message_class(msgtype).get_fields_and_field_types()
    return frozenset(name for name, kind in types.items() if kind == "octet")


class RclpyKit:
    """Builds rclpy messages (:class:`fwds_sim.wire.kit.MessageKit`); a ``byte`` field given
    an int gets the one byte rclpy stores."""

    def make(self, msgtype: str, /, **fields: Any) -> Any:
        for name in _octet_fields(msgtype) & fields.keys():
            fields[name] = bytes((fields[name],))
        return message_class(msgtype)(**fields)


R = TypeVar("R")


def _message(raw: bytes, msgtype: str) -> Any:
    try:
        return deserialize_message(raw, message_class(msgtype))
    except RuntimeError as error:  # rclpy's RMWError: not a message of that type
        raise BadMessageError(RejectReason.MALFORMED, f"not a {msgtype}: {error}") from None


def _read(msg: Any, in_place: Callable[[bytes], R | None], msgtype: str,
          by_field: Callable[[Any], R]) -> R:
    """A message's reading, or its CDR's: in place for the contract's layout, else by field
    after rclpy deserializes it."""
    if isinstance(msg, bytes):
        reading = in_place(msg)
        if reading is not None:
            return reading
        msg = _message(msg, msgtype)
    return by_field(msg)


def parse_odometry(msg: Any, name: str) -> OdomReading:
    """:func:`fwds_sim.wire.odometry.parse_odometry` of a message or its CDR."""
    return _read(msg, lambda raw: read_odometry(raw, name), ODOMETRY_TYPE,
                 lambda m: odometry_wire.parse_odometry(m, name))


def parse_joint_states(msg: Any, model: ModelKind | None) -> JointReading:
    """:func:`fwds_sim.wire.joint_states.parse_joint_states` of a message or its CDR."""
    return _read(msg, lambda raw: read_joint_states(raw, model), JOINT_STATE_TYPE,
                 lambda m: joint_states_wire.parse_joint_states(m, model))


def parse_cmd_drive(msg: Any, robot: RobotParams) -> CommandReading:
    """:func:`fwds_sim.wire.cmd_drive.parse_cmd_drive` of a message or its CDR."""
    return _read(msg, lambda raw: read_cmd_drive(raw, robot), JOINT_STATE_TYPE,
                 lambda m: cmd_drive_wire.parse_cmd_drive(m, robot))


def parse_leader_posture(msg: Any, wheelbase: float) -> PostureReading:
    """:func:`fwds_sim.wire.leader_posture.parse_leader_posture` of a message or its CDR."""
    return _read(msg, lambda raw: read_leader_posture(raw, wheelbase), JOINT_STATE_TYPE,
                 lambda m: leader_posture_wire.parse_leader_posture(m, wheelbase))


KIT = RclpyKit()
"""The kit the contract's messages are built with here."""


def clock(stamp_ns: int) -> Any:
    """:func:`fwds_sim.wire.clock.clock_message`, an rclpy message."""
    return clock_message(KIT, stamp_ns)


def odometry(name: str, robot: RobotParams, stamp_ns: int, state: CarState) -> Any:
    """:func:`fwds_sim.wire.odometry.odometry_message`, an rclpy message."""
    return odometry_wire.odometry_message(KIT, name, robot, stamp_ns, state)


def joint_states(robot: RobotParams, stamp_ns: int, state: CarState) -> Any:
    """:func:`fwds_sim.wire.joint_states.joint_states_message`, an rclpy message."""
    return joint_states_wire.joint_states_message(KIT, robot, stamp_ns, state)


def cmd_drive(robot: RobotParams, stamp_ns: int, command: DriveInput) -> Any:
    """:func:`fwds_sim.wire.cmd_drive.cmd_drive_message`, an rclpy message."""
    return cmd_drive_wire.cmd_drive_message(KIT, robot, stamp_ns, command)


def leader_posture(robot: RobotParams, stamp_ns: int, motion: LeaderMotion,
                   command: DriveInput, wheel_angle: float) -> Any:
    """:func:`fwds_sim.wire.leader_posture.leader_posture_message`, an rclpy message."""
    return leader_posture_wire.leader_posture_message(KIT, robot, stamp_ns, motion, command,
                                                      wheel_angle)


def controller_status(status: ControllerStatus) -> Any:
    """A follower controller's ``DiagnosticStatus``, an rclpy message."""
    return diagnostic_status_message(KIT, controller_fields(status))


def car_status(status: CarStatus) -> Any:
    """A simulated car's ``DiagnosticStatus``, an rclpy message."""
    return diagnostic_status_message(KIT, car_fields(status))


def driver_status(status: DriverStatus) -> Any:
    """The leader driver's ``DiagnosticStatus``, an rclpy message."""
    return diagnostic_status_message(KIT, driver_fields(status))


def diagnostic_array(stamp_ns: int, statuses: list[Any]) -> Any:
    """One ``/diagnostics`` message, an rclpy message."""
    return diagnostic_array_message(KIT, stamp_ns, statuses)


def to_time(stamp_ns: int) -> Any:
    """``builtin_interfaces/Time``, an rclpy message."""
    return stamp_message(KIT, stamp_ns)


__all__ = [
    "BODY_ID", "KIT", "TARGET_ID", "TRAIL_ID", "TRAIL_LENGTH", "WHEEL_ID", "Artist",
    "BadMessageError", "CarState", "CarStatus", "CommandReading", "ControllerStatus",
    "DriverStatus", "JointReading", "OdomReading", "PostureReading", "RclpyKit", "RejectReason",
    "car_posture", "car_status", "clock", "cmd_drive",
    "controller_status", "diagnostic_array", "driver_status", "fields_of", "from_time",
    "header_stamp_ns", "joint_states", "leader_posture", "marker_array_cdr", "message_class",
    "nanoseconds", "odometry", "parse_car_status", "parse_clock", "parse_cmd_drive",
    "parse_diagnostic_array", "parse_joint_states",
    "parse_leader_posture", "parse_odometry", "robot_colours",
]
