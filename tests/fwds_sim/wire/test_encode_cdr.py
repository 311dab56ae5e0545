"""The per-message CDR encoders (:mod:`fwds_sim.wire.encode_cdr`): the bytes rosbags
serializes the Encoder's messages to, rclpy's but for the padding it leaves uninitialised
(and the up to 7 it adds at the end of a JointState), and rclpy reads them back as the
Encoder's messages, for both car models, stamps either side of a second, and any numbers."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from fwds_bringup.bag.format import ROSBAGS_KIT, serialize
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.wire import encode_cdr
from fwds_sim.wire.encode import CarState, Encoder
from tests.support.cdr_support import assert_rclpy_bytes_but_for_padding

ROSBAGS = Encoder(ROSBAGS_KIT)
ROBOTS = {kind: RobotParams(kind, 0.45, 0.06, Limits()) for kind in ModelKind}
finite = st.floats(-50.0, 50.0, allow_nan=False)
stamps = st.sampled_from([0, 999_999_999, 1_000_000_000, 12_345_678_901, 2**40 + 7])


def _messages(kind: ModelKind, stamp: int, x: float, y: float, theta: float, phi: float,
              nu: float, omega: float) -> list[tuple[bytes, Callable[[Encoder], Any]]]:
    """Each encoder's bytes, with the Encoder call that builds the same message."""
    robot = ROBOTS[kind]
    posture = Posture.of(x, y, theta, max(-1.5, min(1.5, phi)))
    command = DriveInput.of(nu, omega)
    state = CarState(posture, command, False, x * 3.0)
    motion = LeaderMotion(posture, np.asarray(nu * 0.9), np.asarray(omega), robot.wheelbase,
                          kind)
    return [
        (encode_cdr.odometry_cdr("f1", robot, stamp, state),
         lambda e: e.odometry("f1", robot, stamp, state)),
        (encode_cdr.joint_states_cdr(robot, stamp, state),
         lambda e: e.joint_states(robot, stamp, state)),
        (encode_cdr.cmd_drive_cdr(robot, stamp, command),
         lambda e: e.cmd_drive(robot, stamp, command)),
        (encode_cdr.leader_posture_cdr(robot, stamp, motion, command, y),
         lambda e: e.leader_posture(robot, stamp, motion, command, y)),
    ]


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(list(ModelKind)), stamp=stamps, x=finite, y=finite, theta=finite,
       phi=finite, nu=finite, omega=finite)
def test_the_bytes_are_rosbags_and_rclpys_but_for_rclpys_padding(
        kind: ModelKind, stamp: int, x: float, y: float, theta: float, phi: float, nu: float,
        omega: float) -> None:
    for ours, build in _messages(kind, stamp, x, y, theta, phi, nu, omega):
        assert ours == serialize(build(ROSBAGS))
        rclpys = build(msgs.ENCODE)
        theirs = serialize_message(rclpys)
        assert len(ours) <= len(theirs) < len(ours) + 8
        assert_rclpy_bytes_but_for_padding(theirs[:len(ours)], ours, 8)
        assert deserialize_message(ours, type(rclpys)) == rclpys


def test_a_jammed_car_and_a_nan_go_through_as_the_encoder_writes_them() -> None:
    robot = ROBOTS[ModelKind.CONVENTIONAL]
    state = CarState(Posture.of(math.nan, 0.0, 0.0, 1.2), DriveInput.of(1.0, 0.0), True, 0.0)
    ours = encode_cdr.odometry_cdr("c", robot, 5, state)
    assert ours == serialize(ROSBAGS.odometry("c", robot, 5, state))
