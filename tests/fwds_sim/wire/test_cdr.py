"""The vectorised CDR codec: byte equality with rclpy, round trips, and what it leaves over."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.wire import cdr
from fwds_sim.wire.contract import (
    DRIVE_JOINTS,
    JOINT_STATE_TYPE,
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    base_frame,
)

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ROBOTS = {"fwds": RobotParams(ModelKind.FWDS, 0.5, 0.05),
          "conventional": RobotParams(ModelKind.CONVENTIONAL, 0.4, 0.08, Limits())}
STAMPS = [0, 10_000_000, 1_999_999_999, 40 * 10**9, 1_765_000_000_123_456_789]


def _rclpy_cdr(message: Any, msgtype: str, layout: cdr.Layout) -> bytes:
    """rclpy's bytes of ``message`` as a subscriber receives them, alignment padding zeroed
    (rclpy leaves it uninitialised; :func:`cdr.pack` and rosbags write zeros): rmw_serialize
    runs 4-8 bytes past the end of a JointState with an empty float64 sequence, so cut where
    rosbags' decoder stops, then pad to a multiple of 4 (what Fast DDS sends)."""
    raw = serialize_message(message)
    if msgtype == JOINT_STATE_TYPE:
        msgdef = TYPESTORE.get_msgdef(msgtype)
        _, end = msgdef.deserialize_cdr_le(raw[4:], 0, msgdef.cls, TYPESTORE)
        raw = raw[:4 + end]
    padded = bytearray(raw + bytes(-len(raw) % 4))
    assert len(padded) == layout.size
    for offset in layout.padding.tolist():
        padded[offset] = 0
    return bytes(padded)


def _rclpy_all(built: list[Any], layout: cdr.Layout) -> list[bytes]:
    return [_rclpy_cdr(message, layout.msgtype, layout) for message in built]


def _stamped(layout: cdr.Layout) -> cdr.Records:
    recs = cdr.records(layout, len(STAMPS))
    cdr.stamp_fields(recs, np.array(STAMPS, dtype=np.int64))
    return recs


def _state(rng: np.random.Generator) -> msgs.CarState:
    x, y, theta, phi, nu, omega, angle = rng.uniform(-3.0, 3.0, 7)
    return msgs.CarState(Posture(x, y, theta, 0.5 * phi), DriveInput(nu, omega), False,
                         float(angle))


def test_clock_packs_to_rclpys_bytes_at_every_stamp() -> None:
    layout = cdr.clock_layout()
    assert cdr.pack(_stamped(layout)) == _rclpy_all([msgs.clock(ns) for ns in STAMPS], layout)


@pytest.mark.parametrize("name", ["leader", "f1", "a_long_robot_name_2"])
def test_odometry_packs_to_rclpys_bytes_for_each_robots_frames(name: str) -> None:
    rng = np.random.default_rng(1)
    robot = ROBOTS["conventional"]
    built = [msgs.odometry(name, robot, ns, _state(rng)) for ns in STAMPS]
    recs = _stamped(cdr.odometry_layout(WORLD_FRAME, base_frame(name)))
    for i, odom in enumerate(built):
        pose, twist = odom.pose.pose, odom.twist.twist
        recs["position"][i] = (pose.position.x, pose.position.y, pose.position.z)
        q = pose.orientation
        recs["orientation"][i] = (q.x, q.y, q.z, q.w)
        recs["linear"][i] = (twist.linear.x, twist.linear.y, twist.linear.z)
        recs["angular"][i] = (twist.angular.x, twist.angular.y, twist.angular.z)
    assert cdr.pack(recs) == _rclpy_all(built, cdr.odometry_layout(WORLD_FRAME, base_frame(name)))


def _joint_layout(first: Any) -> cdr.Layout:
    return cdr.joint_state_layout(first.header.frame_id, list(first.name), len(first.position),
                                  len(first.velocity), len(first.effort))


def _packs_like_rclpy(built: list[Any]) -> None:
    layout = _joint_layout(built[0])
    recs = _stamped(layout)
    for field in ("position", "velocity"):
        if len(getattr(built[0], field)):
            recs[field] = [list(getattr(m, field)) for m in built]
    assert cdr.pack(recs) == _rclpy_all(built, layout)


@pytest.mark.parametrize("model", sorted(ROBOTS))
def test_joint_states_pack_to_rclpys_bytes(model: str) -> None:
    rng = np.random.default_rng(2)
    built = [msgs.joint_states(ROBOTS[model], ns, _state(rng)) for ns in STAMPS]
    assert list(built[0].name) == [STEER_JOINT, DRIVE_JOINTS[ROBOTS[model].model]]
    _packs_like_rclpy(built)


@pytest.mark.parametrize("model", sorted(ROBOTS))
def test_commands_with_empty_position_and_effort_pack_to_rclpys_bytes(model: str) -> None:
    rng = np.random.default_rng(3)
    built = [msgs.cmd_drive(ROBOTS[model], ns, DriveInput(*rng.uniform(-2.0, 2.0, 2)))
             for ns in STAMPS]
    assert len(built[0].position) == 0 and len(built[0].effort) == 0
    _packs_like_rclpy(built)


@pytest.mark.parametrize("model", sorted(ROBOTS))
def test_the_leader_posture_packs_to_rclpys_bytes(model: str) -> None:
    rng = np.random.default_rng(4)
    robot = ROBOTS[model]
    built = []
    for ns in STAMPS:
        state = _state(rng)
        motion = LeaderMotion(state.posture, np.asarray(1.1), state.command.omega,
                              robot.wheelbase, robot.model)
        built.append(msgs.leader_posture(robot, ns, motion, state.command, state.wheel_angle))
    assert list(built[0].name)[:3] == list(POSTURE_JOINTS)
    _packs_like_rclpy(built)


def _filled(layout: cdr.Layout, seed: int) -> cdr.Records:
    recs = _stamped(layout)
    rng = np.random.default_rng(seed)
    for name in layout.dtype.names or ():
        if name not in ("sec", "nanosec"):
            recs[name] = rng.normal(size=recs[name].shape)
    return recs


LAYOUTS = {
    "clock": cdr.clock_layout(),
    "odometry": cdr.odometry_layout(WORLD_FRAME, base_frame("f1")),
    "joint_states": cdr.joint_state_layout("", [STEER_JOINT, "front_wheel"], 2, 2, 0),
    "cmd_drive": cdr.joint_state_layout("", ["rear_wheel", STEER_JOINT], 0, 2, 0),
    "every_sequence": cdr.joint_state_layout("base", ["a", "bc", "def"], 3, 1, 2),
}


@pytest.mark.parametrize("kind", sorted(LAYOUTS))
def test_unpack_returns_what_pack_wrote(kind: str) -> None:
    recs = _filled(LAYOUTS[kind], seed=5)
    decoded, matched = cdr.unpack(LAYOUTS[kind], cdr.pack(recs))
    assert matched.all()
    assert decoded.tobytes() == recs.tobytes()


@pytest.mark.parametrize("kind", sorted(LAYOUTS))
def test_unpack_agrees_with_rosbags_on_every_field(kind: str) -> None:
    layout = LAYOUTS[kind]
    decoded, _ = cdr.unpack(layout, cdr.pack(_filled(layout, seed=6)))
    for i, raw in enumerate(cdr.pack(decoded)):
        message: Any = TYPESTORE.deserialize_cdr(raw, layout.msgtype)
        stamp = message.clock if kind == "clock" else message.header.stamp
        assert (stamp.sec, stamp.nanosec) == (decoded["sec"][i], decoded["nanosec"][i])
        if layout.msgtype == JOINT_STATE_TYPE:
            for field in ("position", "velocity", "effort"):
                expected = decoded[field][i] if field in (layout.dtype.names or ()) else []
                np.testing.assert_array_equal(getattr(message, field), expected)
        elif kind == "odometry":
            q = message.pose.pose.orientation
            np.testing.assert_array_equal((q.x, q.y, q.z, q.w), decoded["orientation"][i])
            np.testing.assert_array_equal(message.twist.covariance,
                                          decoded["twist_covariance"][i])


def _with(raw: bytes, offset: int, data: bytes) -> bytes:
    return raw[:offset] + data + raw[offset + len(data):]


def test_payloads_of_another_layout_are_left_to_the_per_message_path() -> None:
    layout = LAYOUTS["odometry"]
    recs = _filled(layout, seed=7)
    payloads = cdr.pack(recs)
    other_frame = cdr.pack(_filled(cdr.odometry_layout("map", base_frame("f1")), seed=8))[0]
    other_robot = cdr.pack(_filled(cdr.odometry_layout(WORLD_FRAME, base_frame("f2")), 8))[0]
    payloads[1] = _with(payloads[1], 0, b"\x00\x00\x00\x00")  # big endian
    payloads[2] = other_robot  # same length, another string
    payloads[3] = payloads[3] + b"\x00\x00\x00\x00"  # trailing bytes
    decoded, matched = cdr.unpack(layout, [*payloads, other_frame])
    assert matched.tolist() == [True, False, False, False, True, False]
    assert cdr.pack(decoded) == [payloads[0], payloads[4]]


def test_padding_is_ignored_when_matching_since_rclpy_leaves_it_uninitialised() -> None:
    layout = LAYOUTS["cmd_drive"]
    recs = _filled(layout, seed=10)
    packed = cdr.pack(recs)
    assert layout.padding.size
    dirty = bytearray(packed[0])
    for offset in layout.padding.tolist():
        dirty[offset] = 0xA5
    decoded, matched = cdr.unpack(layout, [bytes(dirty), packed[1]])
    assert matched.all()
    np.testing.assert_array_equal(decoded["velocity"], recs["velocity"][:2])
    np.testing.assert_array_equal(decoded["sec"], recs["sec"][:2])


def test_another_joint_list_or_sequence_length_is_not_matched() -> None:
    layout = LAYOUTS["joint_states"]
    mine = cdr.pack(_filled(layout, seed=9))
    reordered = cdr.pack(_filled(cdr.joint_state_layout(
        "", ["front_wheel", STEER_JOINT], 2, 2, 0), seed=9))
    longer = cdr.pack(_filled(cdr.joint_state_layout(
        "", [STEER_JOINT, "front_wheel"], 2, 3, 0), seed=9))
    _, matched = cdr.unpack(layout, [reordered[0], mine[0], longer[0], mine[1]])
    assert matched.tolist() == [False, True, False, True]


def test_stamps_split_into_seconds_and_nanoseconds_as_the_encoders_do() -> None:
    recs = _stamped(cdr.clock_layout())
    assert [(int(s), int(n)) for s, n in zip(recs["sec"], recs["nanosec"], strict=True)] == [
        divmod(ns, 10**9) for ns in STAMPS]
