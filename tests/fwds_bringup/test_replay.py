"""``fwds replay``: the pure planner on a 1 s sim bag, and a replay over DDS into the test."""

from __future__ import annotations

import itertools
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import pytest
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from fwds_bringup.replay import (
    CLOCK_TYPE,
    Bag,
    ReplayOptions,
    plan_replay,
    read_bag,
    timeline,
)
from fwds_kinematics.contract import CLOCK_TOPIC, odom_topic
from fwds_kinematics.errors import ConfigError
from tests.support.bringup_support import short_scenario

if TYPE_CHECKING:
    from tests.support.ros_support import Probe, RosDomain

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ODOM = odom_topic("leader")
SAMPLES = 101
"""Odometry messages of the 1 s bag at dt = 0.01 s (t = 0 .. 1 s)."""


@pytest.fixture(scope="module")
def bag_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("replay")
    scenario = short_scenario(folder, "straight_line", 1.0)
    assert main(["sim", str(scenario), "--out", str(folder / "run")]) == EXIT_OK
    return folder / "run" / "bag"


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
    assert qos[CLOCK_TOPIC].depth == 10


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


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_replay_over_dds_keeps_order_content_and_timing(
        rate: float, bag: Bag, bag_dir: Path, ros_domain: RosDomain, probe: Probe) -> None:
    from nav_msgs.msg import Odometry

    from fwds_sim.node_support import DATA_QOS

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
