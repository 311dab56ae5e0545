"""Reading the nodes' inputs straight from their CDR (each message module's ``read_*``, and
:mod:`fwds_sim.ros.messages`' readers of raw subscriptions): the readings equal those of the
deserialized message for both car models, any numbers and stamps; the same refusals; a
message of another layout is left to the per-message path, which reads it as before."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.wire import cmd_drive, joint_states, leader_posture, odometry
from fwds_sim.wire.car_state import CarState
from fwds_sim.wire.errors import BadMessageError, RejectReason

ROBOTS = {kind: RobotParams(kind, 0.45, 0.06, Limits()) for kind in ModelKind}
WHEELBASE = 0.45
finite = st.floats(-50.0, 50.0, allow_nan=False)
stamps = st.sampled_from([0, 999_999_999, 1_000_000_000, 12_345_678_901, 2**40 + 7])


def _readings(kind: ModelKind, stamp: int, x: float, y: float, theta: float, phi: float,
              nu: float, omega: float) -> list[tuple[Any, Any]]:
    """(read from the CDR, read from the rclpy message the CDR deserializes to) per input."""
    robot = ROBOTS[kind]
    posture = Posture.of(x, y, theta, max(-1.5, min(1.5, phi)))
    command = DriveInput.of(nu, omega)
    state = CarState(posture, command, False, x * 3.0)
    motion = LeaderMotion(posture, np.asarray(nu * 0.9), np.asarray(omega), WHEELBASE, kind)
    odom_raw = odometry.odometry_cdr("f1", robot, stamp, state)
    joints = joint_states.joint_states_cdr(robot, stamp, state)
    drive = cmd_drive.cmd_drive_cdr(robot, stamp, command)
    leader = leader_posture.leader_posture_cdr(robot, stamp, motion, command, y)
    return [
        (odometry.read_odometry(odom_raw, "f1"),
         odometry.parse_odometry(msgs.odometry("f1", robot, stamp, state), "f1")),
        (joint_states.read_joint_states(joints, kind),
         joint_states.parse_joint_states(msgs.joint_states(robot, stamp, state), kind)),
        (joint_states.read_joint_states(joints, None),
         joint_states.parse_joint_states(msgs.joint_states(robot, stamp, state), None)),
        (cmd_drive.read_cmd_drive(drive, robot),
         cmd_drive.parse_cmd_drive(msgs.cmd_drive(robot, stamp, command), robot)),
        (leader_posture.read_leader_posture(leader, WHEELBASE),
         leader_posture.parse_leader_posture(msgs.leader_posture(robot, stamp, motion, command, y),
                                     WHEELBASE)),
    ]


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(list(ModelKind)), stamp=stamps, x=finite, y=finite, theta=finite,
       phi=finite, nu=finite, omega=finite)
def test_each_input_read_from_its_cdr_equals_the_deserialized_messages_reading(
        kind: ModelKind, stamp: int, x: float, y: float, theta: float, phi: float, nu: float,
        omega: float) -> None:
    for in_place, by_field in _readings(kind, stamp, x, y, theta, phi, nu, omega):
        assert in_place is not None
        if isinstance(in_place, leader_posture.PostureReading):
            assert (in_place.stamp_ns, in_place.wheel_angle, in_place.wheel_rate) == (
                by_field.stamp_ns, by_field.wheel_angle, by_field.wheel_rate)
            assert in_place.motion.model is by_field.motion.model
            assert _numbers(in_place.motion) == _numbers(by_field.motion)
        else:
            assert in_place == by_field


def _numbers(motion: LeaderMotion) -> list[float]:
    p = motion.posture
    return [float(v) for v in (p.x, p.y, p.theta, p.phi, motion.speed, motion.omega,
                               motion.wheelbase)]


def _state(phi: float = 0.2, x: float = 1.0) -> CarState:
    return CarState(Posture.of(x, 2.0, 0.3, phi), DriveInput.of(1.0, 0.5), False, 0.0)


def test_a_nan_or_a_steering_angle_past_90_degrees_is_refused_with_the_reason_either_way(
        ) -> None:
    robot = ROBOTS[ModelKind.FWDS]
    nan_odometry = odometry.odometry_cdr("f1", robot, 5, _state(x=math.nan))
    past = joint_states.joint_states_cdr(robot, 5, _state(phi=1.6))
    with pytest.raises(BadMessageError) as error:
        odometry.read_odometry(nan_odometry, "f1")
    assert error.value.reason is RejectReason.NOT_FINITE
    with pytest.raises(BadMessageError) as error:
        msgs.parse_odometry(nan_odometry, "f1")
    assert error.value.reason is RejectReason.NOT_FINITE
    with pytest.raises(BadMessageError) as error:
        msgs.parse_joint_states(past, ModelKind.FWDS)
    assert error.value.reason is RejectReason.STEER_RANGE


def test_another_layout_is_left_to_the_per_message_path_which_reads_it() -> None:
    robot, other = ROBOTS[ModelKind.FWDS], ROBOTS[ModelKind.CONVENTIONAL]
    state = _state()
    joints = msgs.joint_states(robot, 7, state)
    # rclpy's serializer adds bytes after a JointState; another tool may order the joints
    # differently: neither is the contract's layout, both are read by field.
    for message in (joints, type(joints)(header=joints.header, name=joints.name[::-1],
                                          position=joints.position[::-1],
                                          velocity=joints.velocity[::-1])):
        raw = serialize_message(message)
        assert joint_states.read_joint_states(raw, ModelKind.FWDS) is None
        assert msgs.parse_joint_states(raw, ModelKind.FWDS) == joint_states.parse_joint_states(
            joints, ModelKind.FWDS)
    # A car of the other model's joints, or another robot's odometry frame, is not this one's.
    assert joint_states.read_joint_states(
        joint_states.joint_states_cdr(other, 7, state), ModelKind.FWDS) is None
    assert cmd_drive.read_cmd_drive(cmd_drive.cmd_drive_cdr(other, 7, state.command),
                                     robot) is None
    wrong_frame = odometry.odometry_cdr("f2", robot, 7, state)
    assert odometry.read_odometry(wrong_frame, "f1") is None
    with pytest.raises(BadMessageError) as error:
        msgs.parse_odometry(wrong_frame, "f1")
    assert error.value.reason is RejectReason.WRONG_FRAME


def test_bytes_that_are_no_message_are_refused_as_malformed() -> None:
    with pytest.raises(BadMessageError) as error:
        msgs.parse_cmd_drive(b"\x00\x01\x00\x00garbage", ROBOTS[ModelKind.FWDS])
    assert error.value.reason is RejectReason.MALFORMED
