"""Each fixed-layout message's bytes, one message at a time (``*_cdr`` of its module in
:mod:`fwds_sim.wire`): the bytes rosbags serializes the module's message to, rclpy's but for
the padding it leaves uninitialised (and the up to 7 it adds at the end of a JointState), and
rclpy reads them back as the module's messages, for both car models, stamps either side of a
second, and any numbers."""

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
from fwds_sim.wire.car_state import CarState
from fwds_sim.wire.cmd_drive import cmd_drive_cdr, cmd_drive_message
from fwds_sim.wire.joint_states import joint_states_cdr, joint_states_message
from fwds_sim.wire.kit import MessageKit
from fwds_sim.wire.leader_posture import leader_posture_cdr, leader_posture_message
from fwds_sim.wire.odometry import odometry_cdr, odometry_message
from tests.support.cdr_support import assert_rclpy_bytes_but_for_padding

ROBOTS = {kind: RobotParams(kind, 0.45, 0.06, Limits()) for kind in ModelKind}
finite = st.floats(-50.0, 50.0, allow_nan=False)
stamps = st.sampled_from([0, 999_999_999, 1_000_000_000, 12_345_678_901, 2**40 + 7])


def _messages(kind: ModelKind, stamp: int, x: float, y: float, theta: float, phi: float,
              nu: float, omega: float) -> list[tuple[bytes, Callable[[MessageKit], Any]]]:
    """Each message's bytes, with the call that builds the same message over a kit."""
    robot = ROBOTS[kind]
    posture = Posture.of(x, y, theta, max(-1.5, min(1.5, phi)))
    command = DriveInput.of(nu, omega)
    state = CarState(posture, command, False, x * 3.0)
    motion = LeaderMotion(posture, np.asarray(nu * 0.9), np.asarray(omega), robot.wheelbase,
                          kind)
    return [
        (odometry_cdr("f1", robot, stamp, state),
         lambda kit: odometry_message(kit, "f1", robot, stamp, state)),
        (joint_states_cdr(robot, stamp, state),
         lambda kit: joint_states_message(kit, robot, stamp, state)),
        (cmd_drive_cdr(robot, stamp, command),
         lambda kit: cmd_drive_message(kit, robot, stamp, command)),
        (leader_posture_cdr(robot, stamp, motion, command, y),
         lambda kit: leader_posture_message(kit, robot, stamp, motion, command, y)),
    ]


@settings(max_examples=40, deadline=None)
@given(kind=st.sampled_from(list(ModelKind)), stamp=stamps, x=finite, y=finite, theta=finite,
       phi=finite, nu=finite, omega=finite)
def test_the_bytes_are_rosbags_and_rclpys_but_for_rclpys_padding(
        kind: ModelKind, stamp: int, x: float, y: float, theta: float, phi: float, nu: float,
        omega: float) -> None:
    for ours, build in _messages(kind, stamp, x, y, theta, phi, nu, omega):
        assert ours == serialize(build(ROSBAGS_KIT))
        rclpys = build(msgs.KIT)
        theirs = serialize_message(rclpys)
        assert len(ours) <= len(theirs) < len(ours) + 8
        assert_rclpy_bytes_but_for_padding(theirs[:len(ours)], ours, 8)
        assert deserialize_message(ours, type(rclpys)) == rclpys


def test_a_jammed_car_and_a_nan_go_through_as_the_message_builder_writes_them() -> None:
    robot = ROBOTS[ModelKind.CONVENTIONAL]
    state = CarState(Posture.of(math.nan, 0.0, 0.0, 1.2), DriveInput.of(1.0, 0.0), True, 0.0)
    ours = odometry_cdr("c", robot, 5, state)
    assert ours == serialize(odometry_message(ROSBAGS_KIT, "c", robot, 5, state))
