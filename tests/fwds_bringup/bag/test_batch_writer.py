"""A batch run written as a bag: format, metadata, topics, counts and decoded values."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader, Writer
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.bag import batch_writer
from fwds_bringup.bag.batch_writer import write_sim_bag
from fwds_bringup.bag.format import ROSBAGS_KIT, serialize
from fwds_bringup.bag.keys import SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_kinematics.angles import wrap
from fwds_kinematics.batch import (
    Formation,
    InitialState,
    SimResult,
    Timing,
    simulate,
)
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.link import CorruptionKind, Links, LinkSpec
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import Posture
from fwds_sim.ros.qos import CLOCK_QOS, DATA_QOS
from fwds_sim.wire.car_state import front_speed
from fwds_sim.wire.clock import clock_message
from fwds_sim.wire.cmd_drive import cmd_drive_message
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    DRIVE_JOINTS,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    CarKey,
    ControllerKey,
    base_frame,
    car_status_name,
    cmd_drive_topic,
    controller_state_topic,
    controller_status_name,
    delivered_posture_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.controller_state import INDEX, STATE_NAMES, controller_state_cdr
from fwds_sim.wire.errors import BadMessageError
from fwds_sim.wire.joint_states import joint_states_message
from fwds_sim.wire.leader_posture import leader_posture_message, parse_leader_posture
from fwds_sim.wire.odometry import odometry_message
from fwds_sim.wire.status import controller_health
from tests.support.bringup_support import mixed_formation

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
DT, DURATION = 0.01, 2.0
SAMPLES = round(DURATION / DT) + 1
PERIOD_SAMPLES = 10  # the default marker and status period, 0.1 s
SCENARIO_YAML = "name: two-followers\nleader: {profile: circle}\n"


def _simulate(formation: Formation) -> SimResult:
    initial = InitialState(Posture.of(0.0, 0.0, 0.0, np.arcsin(0.05)), (
        Posture.of(-1.5, 0.5, np.deg2rad(-15.0), np.deg2rad(45.0)),
        Posture.of(-0.5, -0.5, np.deg2rad(-15.0), np.deg2rad(-45.0))))
    return simulate(formation, initial, Timing(DT, DURATION))


@pytest.fixture(scope="module")
def formation() -> Formation:
    return mixed_formation()


@pytest.fixture(scope="module")
def result(formation: Formation) -> SimResult:
    return _simulate(formation)


@pytest.fixture(scope="module")
def bag(result: SimResult, formation: Formation, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sim_bag") / "bag"
    write_sim_bag(result, formation, "two-followers", SCENARIO_YAML, path)
    return path


def _messages(bag: Path, topic: str) -> list[tuple[int, Any]]:
    """(log time ns, decoded message) of every message on ``topic``, decoded by rosbags."""
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [(ns, TYPESTORE.deserialize_cdr(raw, c.msgtype))
                for c, ns, raw in reader.messages(connections=connections)]


def _statuses(bag: Path, name: str) -> list[Any]:
    return [s for _, array in _messages(bag, DIAGNOSTICS_TOPIC) for s in array.status
            if s.name == name]


def _metadata(bag: Path) -> dict[str, Any]:
    return cast(dict[str, Any],
                yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"])


def test_the_bag_is_rosbag2_version_9_in_mcap_without_compression(bag: Path) -> None:
    meta = _metadata(bag)
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    assert meta["compression_mode"] == ""
    assert [p.suffix for p in bag.iterdir() if p.name != "metadata.yaml"] == [".mcap"]


def test_custom_data_carries_the_scenario_text_and_name(bag: Path) -> None:
    custom = _metadata(bag)["custom_data"]
    assert custom[SCENARIO_KEY] == SCENARIO_YAML
    assert custom[SCENARIO_NAME_KEY] == "two-followers"


def test_every_topic_has_its_expected_message_count(bag: Path) -> None:
    every_period = math.ceil(SAMPLES / PERIOD_SAMPLES)
    controller_statuses = sum(len(_statuses(bag, controller_status_name(f))) for f in ("f1", "f2"))
    expected = {CLOCK_TOPIC: SAMPLES, LEADER_POSTURE_TOPIC: SAMPLES,
                DIAGNOSTICS_TOPIC: every_period + controller_statuses,
                MARKERS_TOPIC: every_period,
                controller_state_topic("f1"): SAMPLES, controller_state_topic("f2"): SAMPLES}
    for robot in ("leader", "f1", "f2"):
        for topic in (odom_topic(robot), joint_states_topic(robot), cmd_drive_topic(robot)):
            expected[topic] = SAMPLES
    with Reader(bag) as reader:
        counts = {topic: info.msgcount for topic, info in reader.topics.items()}
    assert counts == expected


def test_topics_offer_the_qos_the_live_nodes_offer(bag: Path) -> None:
    for entry in _metadata(bag)["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["serialization_format"] == "cdr"
        (qos,) = meta["offered_qos_profiles"]
        live = CLOCK_QOS if meta["name"] == CLOCK_TOPIC else DATA_QOS
        assert (qos["reliability"], qos["durability"], qos["history"], qos["depth"]) == (
            live.reliability.name.lower(), live.durability.name.lower(),
            live.history.name.lower(), live.depth), meta["name"]


def test_odometry_decodes_to_the_simulated_front_point_and_twist(
        bag: Path, result: SimResult, formation: Formation) -> None:
    robots = [(result.leader, formation.leader.robot)] + [
        (f.car, spec.robot) for f, spec in zip(result.followers, formation.followers,
                                               strict=True)]
    for trace, robot in robots:
        messages = _messages(bag, odom_topic(trace.name))
        ns = np.array([n for n, _ in messages])
        odom = [m for _, m in messages]
        p = trace.posture
        speed = MODELS[robot.model].front_speed(trace.command.nu, p.phi)
        assert np.array_equal(ns, np.rint(result.time * 1e9).astype(np.int64))
        assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in odom] == ns.tolist()
        assert {(m.header.frame_id, m.child_frame_id) for m in odom} == {
            (WORLD_FRAME, base_frame(trace.name))}
        x = np.array([m.pose.pose.position.x for m in odom])
        y = np.array([m.pose.pose.position.y for m in odom])
        yaw = np.array([2.0 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
                        for m in odom])
        twist = np.array([(m.twist.twist.linear.x, m.twist.twist.linear.y,
                           m.twist.twist.angular.z) for m in odom])
        np.testing.assert_allclose(x, p.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(y, p.y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wrap(yaw - p.theta), 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(twist[:, 0], speed * np.cos(p.phi), rtol=0, atol=1e-12)
        np.testing.assert_allclose(twist[:, 1], speed * np.sin(p.phi), rtol=0, atol=1e-12)
        np.testing.assert_allclose(twist[:, 2], speed * np.sin(p.phi) / robot.wheelbase,
                                   rtol=0, atol=1e-12)


def test_commands_decode_to_the_simulated_wheel_rate_and_steering_rate(
        bag: Path, result: SimResult, formation: Formation) -> None:
    robots = [(result.leader, formation.leader.robot)] + [
        (f.car, spec.robot) for f, spec in zip(result.followers, formation.followers,
                                               strict=True)]
    for trace, robot in robots:
        cmds = [m for _, m in _messages(bag, cmd_drive_topic(trace.name))]
        assert {tuple(m.name) for m in cmds} == {(DRIVE_JOINTS[robot.model], STEER_JOINT)}
        velocity = np.array([m.velocity for m in cmds])
        np.testing.assert_allclose(velocity[:, 0], trace.command.nu / robot.wheel_radius,
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(velocity[:, 1], trace.command.omega, rtol=0, atol=1e-12)


def test_joint_states_carry_steering_and_the_integrated_wheel_angle(
        bag: Path, result: SimResult, formation: Formation) -> None:
    follower, robot = result.followers[1].car, formation.followers[1].robot
    states = [m for _, m in _messages(bag, joint_states_topic(follower.name))]
    assert tuple(states[0].name) == (STEER_JOINT, "rear_wheel")
    position = np.array([m.position for m in states])
    velocity = np.array([m.velocity for m in states])
    wheel_rate = follower.command.nu / robot.wheel_radius
    np.testing.assert_allclose(position[:, 0], follower.posture.phi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(velocity[:, 0], follower.command.omega, rtol=0, atol=1e-12)
    np.testing.assert_allclose(velocity[:, 1], wheel_rate, rtol=0, atol=1e-12)
    assert position[0, 1] == 0.0
    np.testing.assert_allclose(np.diff(position[:, 1]), wheel_rate[:-1] * DT, rtol=0,
                               atol=1e-12)


def test_leader_posture_is_one_joint_state_with_the_planar_joint(
        bag: Path, result: SimResult) -> None:
    postures = [m for _, m in _messages(bag, LEADER_POSTURE_TOPIC)]
    assert tuple(postures[0].name) == (*POSTURE_JOINTS, STEER_JOINT, "front_wheel")
    p, nu = result.leader.posture, result.leader.command.nu
    position = np.array([m.position for m in postures])
    velocity = np.array([m.velocity for m in postures])
    np.testing.assert_allclose(position[:, :4], np.column_stack((p.x, p.y, p.theta, p.phi)),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(velocity[:, 0], nu * np.cos(p.theta + p.phi), rtol=0, atol=1e-12)
    np.testing.assert_allclose(velocity[:, 3], result.leader.command.omega, rtol=0, atol=1e-12)


def test_the_controller_state_holds_every_sample_by_joint_name(
        bag: Path, result: SimResult) -> None:
    follower = result.followers[0]
    states = [message for _, message in _messages(bag, controller_state_topic("f1"))]
    assert len(states) == SAMPLES
    assert {tuple(m.name) for m in states} == {STATE_NAMES}
    assert {m.header.frame_id for m in states} == {WORLD_FRAME}
    values = np.array([m.position for m in states])
    assert np.array_equal(values[:, INDEX[ControllerKey.POSITION_ERROR]],
                          follower.position_error)
    assert np.array_equal(values[:, INDEX[ControllerKey.SATURATED]] == 1.0,
                          follower.car.saturated)
    assert not values[:, INDEX[ControllerKey.REJECTED]].any()


def test_each_controller_state_is_what_the_node_publishes_for_its_status(
        result: SimResult, formation: Formation) -> None:
    stamps = np.rint(result.time * 1e9).astype(np.int64)
    settings = batch_writer._settings(formation, SAMPLES - 1, DT)
    for follower, setting in zip(result.followers, settings, strict=True):
        packed = batch_writer.controller_state_cdr(follower, stamps)
        assert packed == [controller_state_cdr(
            int(t), batch_writer._controller_status(follower, k, setting))
            for k, t in enumerate(stamps)]


def test_a_controller_status_says_its_slot_law_and_the_robot_it_follows(
        bag: Path, formation: Formation) -> None:
    for spec in formation.followers:
        (first, *_) = _statuses(bag, controller_status_name(spec.name))
        values = {kv.key: kv.value for kv in first.values}
        assert float(values[ControllerKey.SLOT_DISTANCE]) == float(spec.slot.distance)
        assert float(values[ControllerKey.SLOT_BEARING]) == float(spec.slot.bearing)
        assert values[ControllerKey.LAW] == spec.controller.name.value
        assert values[ControllerKey.FOLLOWS] == formation.leader.name


def test_controller_statuses_go_at_most_every_100_ms_but_at_once_on_a_change_of_health(
        bag: Path, result: SimResult, formation: Formation) -> None:
    keys = {v for k, v in vars(ControllerKey).items() if k.isupper()}
    settings = batch_writer._settings(formation, SAMPLES - 1, DT)
    for follower, setting in zip(result.followers, settings, strict=True):
        name = controller_status_name(follower.car.name)
        sent = [round(ns / (DT * 1e9)) for ns, array in _messages(bag, DIAGNOSTICS_TOPIC)
                if any(status.name == name for status in array.status)]
        health = [controller_health(batch_writer._controller_status(follower, k, setting))
                  for k in range(SAMPLES)]
        expected, last = [], None
        for k in range(SAMPLES):
            if last is None or health[k] != health[last] or k - last >= PERIOD_SAMPLES:
                expected.append(k)
                last = k
        assert sent == expected
        assert len(expected) < SAMPLES / 2  # the rule does thin them out here
        statuses = _statuses(bag, name)
        assert {frozenset(kv.key for kv in st.values) for st in statuses} == {frozenset(keys)}


def test_car_status_is_sent_every_status_period_for_every_robot(bag: Path) -> None:
    for robot in ("leader", "f1", "f2"):
        statuses = _statuses(bag, car_status_name(robot))
        assert len(statuses) == math.ceil(SAMPLES / PERIOD_SAMPLES)
        assert {frozenset(kv.key for kv in s.values) for s in statuses} == {frozenset(
            {CarKey.JAMMED, CarKey.JAM_EVENTS, CarKey.SATURATED, CarKey.REJECTED,
             CarKey.STATES_PUBLISHED})}


def test_markers_draw_body_wheel_trail_per_robot_and_a_target_per_follower(bag: Path) -> None:
    arrays = [m for _, m in _messages(bag, MARKERS_TOPIC)]
    last = arrays[-1].markers
    kinds = {(m.ns, m.id): m.type for m in last}
    line, arrow, sphere = 4, 0, 2  # visualization_msgs/Marker LINE_STRIP, ARROW, SPHERE
    assert kinds == {("leader", 0): line, ("leader", 1): arrow, ("leader", 2): line,
                     ("f1", 0): line, ("f1", 1): arrow, ("f1", 2): line, ("f1", 3): sphere,
                     ("f2", 0): line, ("f2", 1): arrow, ("f2", 2): line, ("f2", 3): sphere}
    assert {m.header.frame_id for m in last} == {WORLD_FRAME}
    trail = next(m for m in last if (m.ns, m.id) == ("f1", 2))
    assert len(trail.points) == len(arrays)  # fewer than 200 periods: the whole run so far


def test_mcap_with_the_ros2_decoder_reads_every_message(bag: Path, result: SimResult) -> None:
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()])
                       .iter_decoded_messages())
    assert len(decoded) == _metadata(bag)["message_count"]
    odom = [m for _, channel, _, m in decoded if channel.topic == odom_topic("f1")]
    np.testing.assert_allclose([m.pose.pose.position.x for m in odom],
                               result.followers[0].car.posture.x, rtol=0, atol=1e-12)


def test_a_jammed_car_reports_no_motion_and_counts_each_jam_once(
        result: SimResult, formation: Formation, tmp_path: Path) -> None:
    follower = result.followers[1]
    jammed = np.zeros(SAMPLES, dtype=np.bool_)
    jammed[20:40] = jammed[60:61] = True
    car = dataclasses.replace(follower.car, jammed=jammed)
    jam_result = dataclasses.replace(
        result, followers=(result.followers[0], dataclasses.replace(follower, car=car)))
    write_sim_bag(jam_result, formation, "jam", "", tmp_path / "bag")
    odom = [m for _, m in _messages(tmp_path / "bag", odom_topic("f2"))]
    speed = np.array([m.twist.twist.linear.x for m in odom])
    assert np.all(speed[jammed] == 0.0) and np.all(speed[~jammed] != 0.0)
    events = [{kv.key: kv.value for kv in s.values}[CarKey.JAM_EVENTS]
              for s in _statuses(tmp_path / "bag", car_status_name("f2"))]
    # The status sent with state k (every 10th) counts the jams up to the step into it.
    assert events[:8] == ["0", "0", "0", "1", "1", "1", "1", "2"]


def test_a_failure_mid_write_leaves_a_readable_bag_of_what_was_written(
        result: SimResult, formation: Formation, tmp_path: Path,
        monkeypatch: pytest.MonkeyPatch) -> None:
    written = 0
    real_write = Writer.write

    def failing_write(self: Writer, connection: Any, timestamp: int, data: Any) -> None:
        nonlocal written
        if written == 500:
            raise OSError("disk full")
        real_write(self, connection, timestamp, data)
        written += 1

    monkeypatch.setattr(Writer, "write", failing_write)
    with pytest.raises(OSError, match="disk full"):
        write_sim_bag(result, formation, "fails", "", tmp_path / "bag")
    monkeypatch.undo()
    with Reader(tmp_path / "bag") as reader:
        assert reader.message_count == 500
        assert sum(1 for _ in reader.messages()) == 500
    assert _messages(tmp_path / "bag", odom_topic("leader"))


def test_a_batch_of_scenarios_is_refused(formation: Formation, tmp_path: Path) -> None:
    two = Posture.of(np.zeros(2), 0.0, 0.0, 0.0)
    initial = InitialState(two, (two, two))
    batch = simulate(formation, initial, Timing(DT, 0.05))
    with pytest.raises(ValueError, match="one scenario"):
        write_sim_bag(batch, formation, "batch", "", tmp_path / "bag")


def _per_message_cdr(result: SimResult, formation: Formation) -> dict[str, list[bytes]]:
    """The fixed-layout topics as the per-message path wrote them: each message built by the
    nodes' message builders over the rosbags kit and serialized by rosbags."""
    kit = ROSBAGS_KIT
    specs = [formation.leader.robot, *(f.robot for f in formation.followers)]
    traces = [result.leader, *(f.car for f in result.followers)]
    cars = [batch_writer._car(trace, robot, result.time)
            for trace, robot in zip(traces, specs, strict=True)]
    out: dict[str, list[bytes]] = {}

    def put(topic: str, message: Any) -> None:
        out.setdefault(topic, []).append(serialize(message))

    for k, ns in enumerate(np.rint(result.time * 1e9).astype(np.int64).tolist()):
        put(CLOCK_TOPIC, clock_message(kit, ns))
        for car in cars:
            state = car.state(k)
            put(odom_topic(car.name), odometry_message(kit, car.name, car.robot, ns, state))
            put(joint_states_topic(car.name), joint_states_message(kit, car.robot, ns, state))
            put(cmd_drive_topic(car.name),
                cmd_drive_message(kit, car.robot, ns, state.command))
        state, robot = cars[0].state(k), cars[0].robot
        speed = front_speed(robot, state.command, float(state.posture.phi), state.jammed)
        motion = LeaderMotion(state.posture, np.asarray(speed), state.command.omega,
                              robot.wheelbase, robot.model)
        put(LEADER_POSTURE_TOPIC, leader_posture_message(kit, robot, ns, motion, state.command,
                                                         state.wheel_angle))
    return out


def test_fixed_layout_topics_are_byte_for_byte_the_per_message_encoders_output(
        result: SimResult, formation: Formation, tmp_path: Path) -> None:
    # Both models, the leader, and a jammed conventional car (speed 0, a -0.0 twist).
    follower = result.followers[1]
    jammed = np.zeros(SAMPLES, dtype=np.bool_)
    jammed[20:40] = True
    car = dataclasses.replace(follower.car, jammed=jammed)
    jam_result = dataclasses.replace(
        result, followers=(result.followers[0], dataclasses.replace(follower, car=car)))
    write_sim_bag(jam_result, formation, "jam", "", tmp_path / "bag")
    expected = _per_message_cdr(jam_result, formation)
    with Reader(tmp_path / "bag") as reader:
        written: dict[str, list[bytes]] = {}
        for connection, _, raw in reader.messages():
            if connection.topic in expected:
                written.setdefault(connection.topic, []).append(bytes(raw))
    assert sorted(written) == sorted(expected)
    for topic, payloads in expected.items():
        assert written[topic] == payloads, topic


def test_an_impaired_link_is_recorded_on_both_sides_what_was_sent_and_what_arrived(
        formation: Formation, tmp_path: Path) -> None:
    spec = LinkSpec(delay=0.05, loss=0.2, duplicate=0.1, reorder=0.1, reorder_delay=0.03,
                    corrupt=0.1, corruption=CorruptionKind.BITS, seed=3)
    initial = InitialState(Posture.of(0.0, 0.0, 0.0, np.arcsin(0.05)), (
        Posture.of(-1.5, 0.5, np.deg2rad(-15.0), np.deg2rad(45.0)),
        Posture.of(-0.5, -0.5, np.deg2rad(-15.0), np.deg2rad(-45.0))))
    impaired = simulate(formation, initial, Timing(DT, DURATION), Links({"f1": spec}))
    write_sim_bag(impaired, formation, "lossy", SCENARIO_YAML, tmp_path / "bag")
    sent = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m
            for _, m in _messages(tmp_path / "bag", LEADER_POSTURE_TOPIC)}
    arrived = _messages(tmp_path / "bag", delivered_posture_topic("f1"))
    link = impaired.followers[0].link
    assert link is not None
    in_run = [d for d in link.deliveries if d.step(DT) < SAMPLES]
    assert len(arrived) == len(in_run) < len(sent)  # some lost, some twice
    with Reader(tmp_path / "bag") as reader:  # f2's link is perfect: nothing to show
        assert delivered_posture_topic("f2") not in {c.topic for c in reader.connections}
    for (log_ns, message), copy in zip(arrived, in_run, strict=True):
        stamp = message.header.stamp.sec * 10**9 + message.header.stamp.nanosec
        assert stamp == round(copy.index * DT * 1e9) and log_ns == round(copy.step(DT) * DT * 1e9)
        if copy.corrupted:  # what the follower's validation refused
            with pytest.raises(BadMessageError):
                parse_leader_posture(message, formation.leader.robot.wheelbase)
        else:
            assert list(message.name) == list(sent[stamp].name)
            np.testing.assert_array_equal(message.position, sent[stamp].position)
    assert any(d.corrupted for d in in_run) and any(d.copy == 1 for d in in_run)
