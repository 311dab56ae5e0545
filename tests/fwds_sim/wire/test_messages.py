"""Builders and parsers of the topic contract: round trips, and what the parsers refuse."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.messages import BadMessageError, RejectReason
from fwds_sim.wire.contract import (
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    ControllerKey,
    Mode,
    base_frame,
    car_status_name,
    controller_status_name,
)
from fwds_sim.wire.origin import CONFLICT_KEY, Conflict, parse_conflicts

FWDS = RobotParams(ModelKind.FWDS, 0.5, 0.05)
CONVENTIONAL = RobotParams(ModelKind.CONVENTIONAL, 0.4, 0.08, Limits())
coordinates = st.floats(-1e3, 1e3)
headings = st.floats(-20.0, 20.0)  # unwrapped: several turns either way
steering = st.floats(-1.55, 1.55)
rates = st.floats(-10.0, 10.0)


def _state(posture: Posture, nu: float = 1.2, omega: float = -0.3, jammed: bool = False,
           wheel_angle: float = 4.0) -> msgs.CarState:
    return msgs.CarState(posture, DriveInput.of(nu, omega), jammed, wheel_angle)


def _wrapped(a: float, b: float) -> float:
    return abs(math.remainder(a - b, math.tau))


@pytest.mark.parametrize("dt", [0.01, 0.001, 0.02, 1 / 3])
def test_sim_time_stamps_are_exact_integer_nanoseconds(dt: float) -> None:
    for k in (0, 1, 3, 7, 100, 6000, 123_457):
        ns = msgs.nanoseconds(k * dt)
        assert ns == round(k * dt * 1e9)
        assert msgs.from_time(msgs.to_time(ns)) == ns
        assert msgs.parse_clock(msgs.clock(ns)) == ns


@given(coordinates, coordinates, headings, steering, rates, rates)
def test_odometry_and_joint_states_round_trip(x: float, y: float, theta: float, phi: float,
                                              nu: float, omega: float) -> None:
    state = _state(Posture.of(x, y, theta, phi), nu, omega)
    odom = msgs.parse_odometry(msgs.odometry("r1", FWDS, 5, state), "r1")
    joints = msgs.parse_joint_states(msgs.joint_states(FWDS, 5, state), ModelKind.FWDS)
    assert (odom.stamp_ns, odom.x, odom.y) == (5, x, y)
    assert _wrapped(odom.theta, theta) <= 4e-15 * max(1.0, abs(theta))
    assert (odom.vx, odom.vy) == (nu * math.cos(phi), nu * math.sin(phi))  # FWDS: V = nu
    assert odom.yaw_rate == nu * math.sin(phi) / FWDS.wheelbase
    assert (joints.phi, joints.omega, joints.wheel_angle) == (phi, omega, 4.0)
    assert joints.wheel_rate == nu / FWDS.wheel_radius
    posture = msgs.car_posture(odom, joints)
    assert (float(posture.x), float(posture.phi)) == (x, phi)


def test_odometry_is_the_front_point_in_the_world_frame_and_a_conventional_cars_speed() -> None:
    phi = 0.4
    state = _state(Posture.of(1.0, 2.0, 0.5, phi), nu=0.8)
    msg = msgs.odometry("r2", CONVENTIONAL, 7, state)
    assert (msg.header.frame_id, msg.child_frame_id) == (WORLD_FRAME, base_frame("r2"))
    speed = float(MODELS[ModelKind.CONVENTIONAL].front_speed(np.asarray(0.8), np.asarray(phi)))
    assert msg.twist.twist.linear.x == pytest.approx(speed * math.cos(phi), abs=1e-15)
    joints = msgs.joint_states(CONVENTIONAL, 7, state)
    assert list(joints.name) == [STEER_JOINT, "rear_wheel"]


def test_a_jammed_car_reports_no_motion_but_its_wheels_turn() -> None:
    state = _state(Posture.of(0.0, 0.0, 0.0, 1.5), nu=1.0, jammed=True)
    twist = msgs.odometry("r", CONVENTIONAL, 0, state).twist.twist
    assert (twist.linear.x, twist.linear.y, twist.angular.z) == (0.0, 0.0, 0.0)
    assert msgs.joint_states(CONVENTIONAL, 0, state).velocity[1] == 1.0 / 0.08


@given(rates, rates)
def test_a_drive_command_round_trips_through_the_wheel_rate(nu: float, omega: float) -> None:
    msg = msgs.cmd_drive(CONVENTIONAL, 9, DriveInput.of(nu, omega))
    assert list(msg.name) == ["rear_wheel", STEER_JOINT]
    reading = msgs.parse_cmd_drive(msg, CONVENTIONAL)
    assert reading.stamp_ns == 9
    assert float(reading.command.omega) == omega
    assert float(reading.command.nu) == pytest.approx(nu, rel=1e-15, abs=0.0)


@given(coordinates, coordinates, headings, steering, st.floats(-10.0, 10.0), rates)
def test_the_leader_posture_round_trips(x: float, y: float, theta: float, phi: float,
                                        speed: float, omega: float) -> None:
    motion = LeaderMotion(Posture.of(x, y, theta, phi), np.asarray(speed), np.asarray(omega),
                          FWDS.wheelbase)
    msg = msgs.leader_posture(FWDS, 11, motion, DriveInput.of(speed, omega), 2.5)
    assert list(msg.name) == [*POSTURE_JOINTS, STEER_JOINT, "front_wheel"]
    reading = msgs.parse_leader_posture(msg, FWDS.wheelbase)
    back = reading.motion
    assert reading.stamp_ns == 11
    assert [float(v) for v in (back.posture.x, back.posture.y, back.posture.theta,
                               back.posture.phi)] == [x, y, theta, phi]
    assert float(back.speed) == pytest.approx(speed, rel=1e-15, abs=1e-300)
    assert float(back.omega) == omega
    assert msg.velocity[2] == speed * math.sin(phi) / FWDS.wheelbase
    assert (reading.wheel_angle, reading.wheel_rate) == (2.5, speed / FWDS.wheel_radius)


def test_a_conventional_leaders_posture_reads_back_as_conventional_from_its_drive_joint() -> None:
    motion = LeaderMotion(Posture.of(0.0, 0.0, 0.0, 0.4), np.asarray(1.0), np.asarray(0.2),
                          CONVENTIONAL.wheelbase, CONVENTIONAL.model)
    msg = msgs.leader_posture(CONVENTIONAL, 5, motion, DriveInput.of(math.cos(0.4), 0.2), 0.0)
    back = msgs.parse_leader_posture(msg, CONVENTIONAL.wheelbase).motion
    assert back.model is ModelKind.CONVENTIONAL
    # its front point speeds up as it steers at held rear speed: V tan(phi) omega
    assert float(back.speed_rate) == pytest.approx(math.tan(0.4) * 0.2, rel=1e-12)


def test_serialized_messages_deserialize_to_equal_messages() -> None:
    state = _state(Posture.of(1.0, -2.0, 3.0, 0.2))
    for msg in (msgs.odometry("r", FWDS, 3, state), msgs.joint_states(FWDS, 3, state),
                msgs.cmd_drive(FWDS, 3, state.command), msgs.clock(3)):
        assert deserialize_message(serialize_message(msg), type(msg)) == msg


def _controller_status(**changes: object) -> msgs.ControllerStatus:
    base = msgs.ControllerStatus("f1", 0.25, -0.125, Posture.of(1.0, 2.0, 3.0, 0.1),
                                 Posture.of(-1.5, 0.5, -0.25, 0.75), Mode.TRACKING, 3, False,
                                 False, False, False, False)
    return dataclasses.replace(base, **changes)  # type: ignore[arg-type]


def test_a_controller_status_has_every_key_and_its_level() -> None:
    status = _controller_status(rejected={RejectReason.WRONG_STAMP: 2})
    msg = msgs.controller_status(status)
    keys = {v for k, v in vars(ControllerKey).items() if k.isupper()}
    assert {kv.key for kv in msg.values} == keys | {"rejected.wrong_stamp"}
    assert (msg.name, msg.message, msg.hardware_id) == (controller_status_name("f1"),
                                                        Mode.TRACKING, "f1")
    assert msg.level == msg.OK
    values = {kv.key: kv.value for kv in msg.values}
    assert (values["rejected.wrong_stamp"], values[ControllerKey.REJECTED]) == ("2", "2")
    assert [float(values[k]) for k in (ControllerKey.POSITION_ERROR, ControllerKey.HEADING_ERROR,
                                       ControllerKey.REFERENCE_THETA, ControllerKey.STATE_PHI)
            ] == [0.25, -0.125, 3.0, 0.75]
    assert values[ControllerKey.FRAME_SWITCHES] == "3"
    assert msgs.controller_status(_controller_status(saturated=True)).level == msg.WARN
    assert msgs.controller_status(_controller_status(mode=Mode.STALE_INPUT)).level == msg.WARN
    assert msgs.controller_status(_controller_status(diverged=True)).level == msg.ERROR


def test_a_clean_status_has_exactly_the_contracts_keys() -> None:
    keys = {kv.key for kv in msgs.controller_status(_controller_status()).values}
    assert keys == {v for k, v in vars(ControllerKey).items() if k.isupper()}


def test_a_car_status_says_why_it_warns_and_round_trips() -> None:
    ok = msgs.car_status(msgs.CarStatus("c", False, 0, False))
    assert (ok.name, ok.level, ok.message) == (car_status_name("c"), ok.OK, "ok")
    timed_out = msgs.CarStatus("c", True, 2, True, timed_out=True,
                               rejected={RejectReason.NOT_FINITE: 1})
    msg = msgs.car_status(timed_out)
    assert (msg.level, msg.message) == (msg.WARN, "command timeout: stopped")
    assert msgs.parse_car_status(msgs.fields_of(msg)) == timed_out


def _odometry(x: float = 0.0) -> Any:
    msg = msgs.odometry("r", FWDS, 0, _state(Posture.of(0.0, 0.0, 0.0, 0.0)))
    msg.pose.pose.position.x = x
    return msg


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_refused(value: float) -> None:
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_odometry(_odometry(x=value), "r")
    assert caught.value.reason is RejectReason.NOT_FINITE
    state = _state(Posture.of(0.0, 0.0, 0.0, 0.0), omega=value)
    for parse in (lambda: msgs.parse_joint_states(msgs.joint_states(FWDS, 0, state), None),
                  lambda: msgs.parse_cmd_drive(msgs.cmd_drive(FWDS, 0, state.command), FWDS)):
        with pytest.raises(BadMessageError) as caught:
            parse()
        assert caught.value.reason is RejectReason.NOT_FINITE


def test_a_wrong_frame_is_refused() -> None:
    msg = _odometry()
    msg.header.frame_id = "map"
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_odometry(msg, "r")
    assert caught.value.reason is RejectReason.WRONG_FRAME
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_odometry(_odometry(), "another_robot")  # child frame r/base_link
    assert caught.value.reason is RejectReason.WRONG_FRAME


def test_a_steering_angle_past_90_degrees_is_refused() -> None:
    past = math.pi / 2 + 1e-9
    joints = msgs.joint_states(FWDS, 0, _state(Posture.of(0.0, 0.0, 0.0, past)))
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_joint_states(joints, ModelKind.FWDS)
    assert caught.value.reason is RejectReason.STEER_RANGE
    motion = LeaderMotion(Posture.of(0.0, 0.0, 0.0, -past), np.asarray(1.0), np.asarray(0.0),
                          0.5)
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_leader_posture(msgs.leader_posture(FWDS, 0, motion, DriveInput.of(1.0, 0.0),
                                                      0.0), 0.5)
    assert caught.value.reason is RejectReason.STEER_RANGE


def test_missing_joints_mismatched_arrays_and_bad_quaternions_are_refused() -> None:
    state = _state(Posture.of(0.0, 0.0, 0.0, 0.0))
    joints = msgs.joint_states(FWDS, 0, state)
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_joint_states(joints, ModelKind.CONVENTIONAL)  # no rear_wheel
    assert caught.value.reason is RejectReason.MISSING_JOINT
    joints.velocity = [0.0]
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_joint_states(joints, ModelKind.FWDS)
    assert caught.value.reason is RejectReason.MALFORMED
    odom = msgs.odometry("r", FWDS, 0, state)
    odom.pose.pose.orientation.w = 0.5
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_odometry(odom, "r")
    assert caught.value.reason is RejectReason.MALFORMED


def test_a_status_carries_its_conflicts_warns_and_round_trips() -> None:
    conflict = Conflict("/formation/leader_posture", "/intruder", "0a1b", "2026-12-18T03:00:00Z")
    status = _controller_status(conflicts=(conflict, dataclasses.replace(conflict, gid="ff")))
    msg = msgs.controller_status(status)
    assert msg.level == msg.WARN
    assert parse_conflicts(dict(msgs.fields_of(msg).values)) == status.conflicts
    car = msgs.CarStatus("c", False, 0, False, conflicts=(conflict,))
    car_msg = msgs.car_status(car)
    assert (car_msg.level, car_msg.message) == (car_msg.WARN, "publisher conflict")
    assert msgs.parse_car_status(msgs.fields_of(car_msg)) == car


def test_a_malformed_conflict_is_refused_as_malformed() -> None:
    fields = msgs.fields_of(msgs.car_status(msgs.CarStatus("c", False, 0, False)))
    broken = dataclasses.replace(fields, values=[*fields.values, (CONFLICT_KEY, "garbage")])
    with pytest.raises(BadMessageError) as caught:
        msgs.parse_car_status(broken)
    assert caught.value.reason is RejectReason.MALFORMED
