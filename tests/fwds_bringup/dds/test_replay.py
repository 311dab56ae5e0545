"""``fwds replay``: the pure planner on a 1 s sim bag, a replay over DDS into the test, and
record -> replay -> record again (the project's recorder both times) at rates 1 and 2."""

from __future__ import annotations

import itertools
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import numpy.typing as npt
import pytest
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.bag.keys import SCENARIO_KEY
from fwds_bringup.bag.reader import Bag, read_bag
from fwds_bringup.bag.schedule import ReplayOptions, plan_replay, timeline
from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from fwds_bringup.launch.graph import Topic
from fwds_kinematics.errors import ConfigError
from fwds_sim.wire.contract import CLOCK_TOPIC, CLOCK_TYPE, RunMode, odom_topic
from fwds_sim.wire.qos import QosKind
from tests.support.bringup_support import run_sim, short_scenario

if TYPE_CHECKING:
    from tests.support.ros_support import Probe, RosDomain

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ODOM = odom_topic("leader")
SAMPLES = 101
"""Odometry messages of the 1 s bag at dt = 0.01 s (t = 0 .. 1 s)."""
ORDER_TOLERANCE_NS = 1_000_000
"""Messages whose original log times are closer than this (1 ms; a lockstep bag's distinct
log times are a step, 10 ms, apart) may come back in either order."""
SPACING_TOLERANCE = 0.0025
"""How far (s) a re-recorded spacing between two consecutive messages may be from the
original's divided by the rate: half the 5 ms between two steps at rate 2. Measured over 30
re-recordings of the 2 s run bag, some while other test suites loaded both cores: p50 0.015 ms,
p99 at most 2.0 ms."""
SPACING_SHARE = 0.99
"""The share of the spacings that must be within :data:`SPACING_TOLERANCE`: the rest are the
shared machine's scheduling hiccups, measured up to 27 ms ..."""
HICCUP_LIMIT = 0.1
"""... and bounded by this (s) all the same."""
SPAN_TOLERANCE = 0.05
"""How far (s) the re-recording's first-to-last time may be from the original's over the rate
(measured within 10 ms)."""


@pytest.fixture(scope="module")
def bag_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sim(tmp_path_factory.mktemp("replay"), "straight_line", 1.0) / "bag"


@pytest.fixture(scope="module")
def bag(bag_dir: Path) -> Bag:
    return read_bag(bag_dir)


def _stamps_ns(raws: list[bytes], msgtype: str) -> list[int]:
    stamps = []
    for raw in raws:
        stamp = cast(Any, _TYPESTORE.deserialize_cdr(raw, msgtype)).header.stamp
        stamps.append(stamp.sec * 10**9 + stamp.nanosec)
    return stamps


def test_a_plain_pass_keeps_every_message_at_its_log_time(bag: Bag) -> None:
    plan = plan_replay(bag, ReplayOptions())
    assert len(plan.messages) == len(bag.messages)
    assert [m.at for m in plan.messages] == [m.log_ns / 1e9 for m in bag.messages]
    assert plan.period == pytest.approx(1.0)
    qos = {t.name: t.qos for t in plan.topics}
    assert (qos[ODOM].reliable, qos[ODOM].transient_local, qos[ODOM].depth) == (True, False, 100)
    assert qos[CLOCK_TOPIC].keep_all and qos[ODOM].keep_all


def test_topics_exclude_and_remap_choose_and_rename(bag: Bag) -> None:
    cmd = "/leader/cmd_drive"
    plan = plan_replay(bag, ReplayOptions(topics=(ODOM, cmd), exclude=(cmd,),
                                          remaps=((ODOM, "/replayed/odom"),)))
    assert [t.name for t in plan.topics] == ["/replayed/odom"]
    assert plan.topics[0].msgtype == "nav_msgs/msg/Odometry"
    assert {m.topic for m in plan.messages} == {"/replayed/odom"}
    assert len(plan.messages) == SAMPLES


def test_offset_and_rate_shift_and_scale_the_times(bag: Bag) -> None:
    plan = plan_replay(bag, ReplayOptions(topics=(ODOM,), start_offset=0.5, rate=2.0))
    assert [m.bag_ns for m in plan.messages] == [k * 10**7 for k in range(50, SAMPLES)]
    assert [m.at for m in plan.messages] == pytest.approx(
        [(k * 0.01 - 0.5) / 2 for k in range(50, SAMPLES)])
    assert plan.period == pytest.approx(0.25)


def test_a_loop_repeats_the_pass_end_to_end(bag: Bag) -> None:
    plan = plan_replay(bag, ReplayOptions(topics=(ODOM,)))
    three = list(timeline(plan, 3))
    assert len(three) == 3 * SAMPLES
    assert [m.bag_ns for m in three[SAMPLES:2 * SAMPLES]] == [m.bag_ns for m in plan.messages]
    assert three[2 * SAMPLES].at == pytest.approx(2.0)
    assert all(a.at <= b.at for a, b in itertools.pairwise(three))


def test_clock_ticks_before_each_log_time_instead_of_the_bags_clock(bag: Bag) -> None:
    plan = plan_replay(bag, ReplayOptions(topics=(ODOM, CLOCK_TOPIC), clock=True))
    topics = [m.topic for m in plan.messages]
    assert topics == [CLOCK_TOPIC, ODOM] * SAMPLES
    ticks = [m for m in plan.messages if m.topic == CLOCK_TOPIC]
    clock = cast(Any, _TYPESTORE.deserialize_cdr(ticks[7].raw, CLOCK_TYPE)).clock
    assert clock.sec * 10**9 + clock.nanosec == ticks[7].bag_ns == 7 * 10**7


def test_a_bare_mcap_file_plans_the_same(bag: Bag, bag_dir: Path) -> None:
    (mcap_file,) = bag_dir.glob("*.mcap")
    assert read_bag(mcap_file).topics == bag.topics


def test_an_unknown_topic_is_refused_naming_it_and_the_bags_topics(
        bag: Bag, bag_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ConfigError, match="/nope"):
        plan_replay(bag, ReplayOptions(topics=("/nope",)))
    assert main(["replay", str(bag_dir), "--topics", "/nope"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "/nope" in err and ODOM in err


def test_a_missing_or_damaged_bag_exits_2_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(tmp_path / "nothing")]) == EXIT_BAD_INPUT
    assert "nothing" in capsys.readouterr().err
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(b"\x89MCAP0\r\n garbage")
    assert main(["replay", str(cut)]) == EXIT_BAD_INPUT
    assert "cut.mcap" in capsys.readouterr().err


@pytest.mark.dds
@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_replay_over_dds_keeps_order_content_and_timing(
        rate: float, bag: Bag, bag_dir: Path, ros_domain: RosDomain, probe: Probe) -> None:
    from nav_msgs.msg import Odometry

    from fwds_sim.ros.qos import DATA_QOS

    arrivals: list[tuple[float, Any]] = []
    probe.node.create_subscription(
        Odometry, ODOM, lambda msg: arrivals.append((time.monotonic(), msg)), DATA_QOS)
    replay = subprocess.Popen(
        [sys.executable, "-m", "fwds_bringup.cli", "replay", str(bag_dir), "--topics", ODOM,
         "--rate", str(rate), "--domain-id", str(ros_domain.domain_id)],
        env=ros_domain.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        probe.spin_until(lambda: len(arrivals) >= SAMPLES or replay.poll() is not None, 20.0)
        probe.spin_for(0.2)  # what may still be in flight after the process ended
        assert replay.wait(10) == EXIT_OK
    finally:
        if replay.poll() is None:
            replay.kill()
            replay.wait()
    expected = [m.raw for m in bag.messages if m.topic == ODOM]
    received = [msg for _, msg in arrivals]
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in received] == (
        _stamps_ns(expected, "nav_msgs/msg/Odometry"))
    decoded = [cast(Any, _TYPESTORE.deserialize_cdr(raw, "nav_msgs/msg/Odometry"))
               for raw in expected]
    assert [m.pose.pose.position.x for m in received] == [
        d.pose.pose.position.x for d in decoded]
    duration = arrivals[-1][0] - arrivals[0][0]
    assert duration == pytest.approx(1.0 / rate, rel=0.3)


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2 s lockstep ``fwds run`` of the default scenario: its bag."""
    from fwds_bringup.dds.orchestrator import Status, run
    from fwds_bringup.launch.options import RunOptions
    from fwds_bringup.scenario.scenario import load_scenario
    from tests.support.dds_support import domain

    folder = tmp_path_factory.mktemp("lockstep")
    scenario = load_scenario(short_scenario(folder, "default", 2.0))
    assert run(scenario, RunOptions(folder / "run", RunMode.LOCKSTEP, domain())).status is (
        Status.OK)
    return folder / "run" / "bag"


def _on_the_wire(raw: bytes) -> bytes:
    """``raw`` as a subscriber in another process receives it: Fast DDS pads the serialized
    payload with zeros to a multiple of 4 bytes (measured; only ``/fwds/start`` of a run bag
    is not a multiple already, the recorder having taken it from its own publisher)."""
    return raw + bytes(-len(raw) % 4)


def _log_times(original: Bag, again: Bag
               ) -> tuple[list[str], npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Each original message's topic, log time and re-recorded log time (ns), in the
    original's order, matching the i-th message of a topic to the i-th re-recorded one once
    their bytes are checked equal."""
    recorded: dict[str, list[tuple[int, bytes]]] = {}
    for message in again.messages:
        recorded.setdefault(message.topic, []).append((message.log_ns, message.raw))
    taken = dict.fromkeys(recorded, 0)
    topics, before, after = [], [], []
    for message in original.messages:
        index = taken[message.topic]
        log_ns, raw = recorded[message.topic][index]
        assert raw == _on_the_wire(message.raw), f"{message.topic} message {index}"
        taken[message.topic] = index + 1
        topics.append(message.topic)
        before.append(message.log_ns)
        after.append(log_ns)
    assert taken == {topic: len(messages) for topic, messages in recorded.items()}
    return topics, np.array(before, dtype=np.int64), np.array(after, dtype=np.int64)


@pytest.mark.dds
@pytest.mark.timeout(90)
@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_record_replay_and_record_again_gives_the_same_messages_in_order_at_scaled_times(
        rate: float, run_bag: Path, ros_domain: RosDomain, tmp_path: Path) -> None:
    from fwds_bringup.dds.bag_recorder import BagRecorder

    original = read_bag(run_bag)
    topics = [Topic(t.name, t.msgtype, QosKind.GATE if t.qos.transient_local else QosKind.DATA)
              for t in original.topics]
    with BagRecorder(topics, tmp_path / "again", ros_domain.domain_id,
                     node_name="rerecorder") as recorder:
        replay = subprocess.Popen(
            [sys.executable, "-m", "fwds_bringup.cli", "replay", str(run_bag), "--rate",
             str(rate), "--domain-id", str(ros_domain.domain_id)],
            env=ros_domain.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        try:
            assert recorder.spin_until(lambda: replay.poll() is not None, 30.0)
            recorder.drain()
        finally:
            if replay.poll() is None:
                replay.kill()
            replay.wait()
    assert replay.returncode == EXIT_OK
    again = read_bag(tmp_path / "again")
    assert again.topics == original.topics  # names, types, offered QoS and counts
    assert SCENARIO_KEY in original.custom_data
    topics_in_order, before, after = _log_times(original, again)

    # The global order: in the re-recording's order, no message's original time is earlier
    # than one already seen by more than the tolerance.
    order = np.argsort(after, kind="stable")
    seen = np.maximum.accumulate(before[order])
    late = np.flatnonzero(seen - before[order] > ORDER_TOLERANCE_NS)
    assert late.size == 0, [topics_in_order[i] for i in order[late[:5]]]

    errors = np.abs(np.diff(after) - np.diff(before) / rate) / 1e9
    within = float(np.mean(errors <= SPACING_TOLERANCE))
    worst = float(errors.max())
    print(f"rate {rate:g}: {errors.size} spacings, p50 {np.median(errors) * 1e3:.3f} ms, "
          f"p99 {np.percentile(errors, 99) * 1e3:.3f} ms, max {worst * 1e3:.3f} ms")
    assert within >= SPACING_SHARE, f"{within:.2%} within {SPACING_TOLERANCE * 1e3:g} ms"
    assert worst <= HICCUP_LIMIT
    span = (after[-1] - after[0]) / 1e9
    assert span == pytest.approx((before[-1] - before[0]) / 1e9 / rate, abs=SPAN_TOLERANCE)
