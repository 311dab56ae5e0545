"""The recorder's pure parts: stamps from CDR bytes, the lockstep clock and end, QoS, latency;
and a :class:`BagRecorder` of its own over DDS: any topic, at receive times."""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, cast

import pytest
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String
from visualization_msgs.msg import Marker, MarkerArray

from fwds_bringup.bag.reader import read_bag
from fwds_bringup.dds import bag_recorder
from fwds_bringup.dds.bag_recorder import Every, PublisherLog, offered_qos
from fwds_bringup.dds.lockstep import Lockstep, step_of, step_stamp
from fwds_bringup.launch.graph import Topic
from fwds_sim.ros.origin import FULL_REFRESH_POLLS
from fwds_sim.wire.qos import QosKind
from fwds_sim.wire.time import first_stamp_ns
from tests.support.graph_support import Endpoint

if TYPE_CHECKING:
    from tests.support.ros_support import Probe, RosDomain

STAMP = Time(sec=1_797_000_123, nanosec=456_789_012)
STAMP_NS = 1_797_000_123_456_789_012


@pytest.mark.parametrize(("message", "msgtype"), [
    (Odometry(header=Header(stamp=STAMP)), "nav_msgs/msg/Odometry"),
    (JointState(header=Header(stamp=STAMP), name=["a"], velocity=[1.0]),
     "sensor_msgs/msg/JointState"),
    (DiagnosticArray(header=Header(stamp=STAMP)), "diagnostic_msgs/msg/DiagnosticArray"),
    (Header(stamp=STAMP, frame_id="x"), "std_msgs/msg/Header"),
    (Clock(clock=STAMP), "rosgraph_msgs/msg/Clock"),
    (MarkerArray(markers=[Marker(header=Header(stamp=STAMP)), Marker()]),
     "visualization_msgs/msg/MarkerArray"),
])
def test_the_stamp_is_read_from_the_cdr_bytes(message: object, msgtype: str) -> None:
    assert first_stamp_ns(serialize_message(message), msgtype) == STAMP_NS


def test_messages_without_a_stamp_have_none() -> None:
    assert first_stamp_ns(serialize_message(String(data="car_leader")),
                          "std_msgs/msg/String") is None
    assert first_stamp_ns(serialize_message(MarkerArray()),
                          "visualization_msgs/msg/MarkerArray") is None


def test_steps_and_their_stamps_round_trip() -> None:
    dt = 0.01
    for k in (0, 1, 7, 4000, 123_456):
        assert step_of(step_stamp(k, dt), dt) == k
    assert step_stamp(3, 0.1) == 300_000_000  # round(), not int(): 3 * 0.1 = 0.30000000000000004


def test_the_clock_ticks_once_every_car_has_reported_the_step() -> None:
    lock = Lockstep(("a", "b"), 0.1, steps=2)
    ns = [step_stamp(k, 0.1) for k in range(3)]
    assert lock.odometry("a", ns[0]) == []
    assert lock.odometry("b", ns[0]) == [0]
    # Out of order: b's step 1 and even its step 2 before a's step 1.
    assert lock.odometry("b", ns[1]) == []
    assert lock.odometry("b", ns[2]) == []
    assert lock.odometry("a", ns[1]) == [1]
    assert lock.odometry("a", ns[2]) == [2]
    assert lock.clock_step == 2
    assert "commands answering step 2" in lock.waiting_for()


def test_the_run_ends_when_every_robot_has_answered_the_last_step() -> None:
    lock = Lockstep(("a", "b"), 0.1, steps=1)
    for robot in ("a", "b"):
        for k in (0, 1):
            lock.odometry(robot, step_stamp(k, 0.1))
    lock.command("a", step_stamp(0, 0.1))
    lock.command("a", step_stamp(1, 0.1))
    lock.command("b", step_stamp(0, 0.1))
    assert not lock.finished
    assert lock.shortfall() == ["b: commands 1 of 2"]
    lock.command("b", step_stamp(1, 0.1))
    assert lock.finished
    assert lock.shortfall() == []


def test_a_missing_state_is_named() -> None:
    lock = Lockstep(("a", "b"), 0.5, steps=4)
    lock.odometry("a", 0)
    assert lock.waiting_for() == "odometry of step 0 (t = 0 s) from b"


def test_every_is_due_once_per_period_counted_from_the_last_time_it_was(
        monkeypatch: pytest.MonkeyPatch) -> None:
    clock = [100.0]
    monkeypatch.setattr(time, "monotonic", lambda: clock[0])
    later, now = Every(0.5), Every(0.5, now=True)
    assert (later.due(), now.due(), now.due()) == (False, True, False)
    clock[0] = 100.4
    assert (later.due(), now.due()) == (False, False)
    clock[0] = 100.5
    assert (later.due(), later.due(), now.due()) == (True, False, True)
    clock[0] = 100.9
    assert later.due() is False  # 0.5 s from 100.5, when it was last due
    clock[0] = 101.0
    assert later.due() is True


class _Graph:
    """The publishers of each topic as the test sets them, and how often each was listed."""

    def __init__(self) -> None:
        self.publishers: dict[str, list[Endpoint]] = {"/a": [], "/b": []}
        self.listed: Counter[str] = Counter()

    def get_publishers_info_by_topic(self, topic: str) -> list[Endpoint]:
        self.listed[topic] += 1
        return list(self.publishers[topic])

    def add(self, topic: str, node: str, gid: int) -> None:
        self.publishers[topic].append(Endpoint(node, "/", [gid] * 16))


def test_the_publisher_log_lists_a_topic_when_its_matched_count_changes_and_all_now_and_then(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bag_recorder, "PUBLISHER_POLL", 0.0)  # every poll is due
    graph, matched = _Graph(), {"/a": 1, "/b": 1}
    graph.add("/a", "car", 1)
    graph.add("/b", "controller", 2)
    log = PublisherLog(cast(Node, graph), ["/a", "/b"], {"/a": ["/car"], "/b": ["/controller"]},
                       matched.__getitem__)
    log.poll()
    log.poll()  # the same counts: nothing listed again
    assert graph.listed == {"/a": 1, "/b": 1}
    graph.add("/b", "intruder", 3)
    matched["/b"] = 2
    log.poll()
    assert graph.listed == {"/a": 1, "/b": 2}
    for _ in range(FULL_REFRESH_POLLS):
        log.poll()
    assert graph.listed == {"/a": 2, "/b": 3}  # every topic, whatever its count
    notes = {note["node"]: note for note in yaml.safe_load(log.yaml())}
    assert {node: note["expected"] for node, note in notes.items()} == {
        "/car": True, "/controller": True, "/intruder": False}
    assert all(note["first_seen"] <= note["last_seen"] for note in notes.values())


def test_offered_qos_is_recorded_as_rosbag2_spells_it() -> None:
    profile = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,  # type: ignore[no-untyped-call]
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    profile.deadline = Duration(seconds=0.5)
    qos = offered_qos(profile)
    assert qos.depth == 100
    assert qos.reliability is QosReliability.RELIABLE
    assert qos.durability is QosDurability.TRANSIENT_LOCAL
    assert (qos.deadline.sec, qos.deadline.nsec) == (0, 500_000_000)


@pytest.mark.dds
def test_a_bag_recorder_records_any_topic_at_receive_times_with_the_offered_qos(
        ros_domain: RosDomain, probe: Probe, tmp_path: Path) -> None:
    from fwds_bringup.dds.bag_recorder import BagRecorder
    from fwds_sim.ros.qos import GATE_QOS

    topic = Topic("/some/notes", "std_msgs/msg/String", QosKind.GATE)
    publisher = probe.publisher(String, topic.name, GATE_QOS)
    with BagRecorder([topic], tmp_path / "bag", ros_domain.domain_id,
                     node_name="notes_recorder", custom_data={"note": "kept"}) as recorder:
        assert recorder.spin_until(
            lambda: recorder.subscriptions[topic.name].get_publisher_count() >= 1, 10.0)
        sent = []
        for text in ("one", "two", "three"):
            sent.append(time.time_ns())
            publisher.publish(String(data=text))
            assert recorder.spin_until(lambda: recorder.messages >= len(sent), 10.0)
        received = time.time_ns()
    bag = read_bag(tmp_path / "bag")
    assert [(t.name, t.msgtype, t.qos.transient_local, t.count) for t in bag.topics] == [
        (topic.name, topic.msgtype, True, 3)]
    assert bag.custom_data == {"note": "kept"}
    log_times = [m.log_ns for m in bag.messages]
    assert all(a <= b for a, b in zip(sent, log_times, strict=True))
    assert all(b < a for a, b in zip([*sent[1:], received], log_times, strict=True))


@pytest.mark.dds
def test_a_bag_recorder_puts_what_it_received_into_the_file_before_it_closes(
        ros_domain: RosDomain, probe: Probe, tmp_path: Path) -> None:
    from fwds_bringup.bag.mcap_scan import McapTopic, scan_mcap
    from fwds_bringup.dds.bag_recorder import FLUSH_PERIOD, BagRecorder
    from fwds_sim.ros.qos import GATE_QOS

    topic = Topic("/some/notes", "std_msgs/msg/String", QosKind.GATE)
    publisher = probe.publisher(String, topic.name, GATE_QOS)
    with BagRecorder([topic], tmp_path / "bag", ros_domain.domain_id,
                     node_name="flushing_recorder") as recorder:
        assert recorder.spin_until(
            lambda: recorder.subscriptions[topic.name].get_publisher_count() >= 1, 10.0)
        for text in ("one", "two", "three"):
            publisher.publish(String(data=text))
        assert recorder.spin_until(lambda: recorder.messages >= 3, 10.0)
        before = time.monotonic()
        recorder.spin_until(lambda: time.monotonic() - before > 2 * FLUSH_PERIOD, 10.0)
        on_disk: list[str] = []

        def take(channel: McapTopic, _log_ns: int, _raw: bytes) -> None:
            on_disk.append(channel.topic)

        (file,) = (tmp_path / "bag").glob("*.mcap")
        scan = scan_mcap(file, take)
        assert scan.truncation is not None  # no footer yet: the bag is still open
        assert on_disk == [topic.name] * 3
