"""``fwds run`` over DDS: one process per node, each run in a domain of its own, on loopback.

Lockstep equals the batch simulator; realtime converges and measures latency; a run stopped
by SIGINT or broken by a dying node still leaves a readable bag of everything up to then.
Scenarios are cut to a few seconds so the whole file stays around a minute.
"""

from __future__ import annotations

import dataclasses
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.bag.info import bag_info
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.cli import EXIT_OK, main
from fwds_bringup.dds.lockstep import step_of
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.launch.params import node_specs
from fwds_bringup.scenario.scenario import load_scenario
from fwds_kinematics.batch import simulate
from fwds_sim.wire.contract import LEADER_POSTURE_TOPIC, RunMode, cmd_drive_topic, odom_topic
from tests.support.bringup_support import short_scenario
from tests.support.cdr_support import assert_decodes_as_rosbags
from tests.support.dds_support import (
    assert_postures_equal,
    domain,
    finish,
    interrupt,
    kill_node,
    processes_naming,
    read_with_mcap,
    read_with_rosbags,
    start_run,
)
from tests.support.metrics_support import valid_document

pytestmark = pytest.mark.dds  # every test runs fwds run

ROBOTS = ("leader", "follower1", "follower2")


@pytest.mark.timeout(120)
def test_lockstep_equals_the_batch_simulator_and_converges(tmp_path: Path) -> None:
    scenario = load_scenario(short_scenario(tmp_path, "default", 5.0))
    out = tmp_path / "run"
    # One process per node: each has its params file and its log.
    result = run(scenario, RunOptions(out, RunMode.LOCKSTEP, domain(), layout=Layout.PER_NODE))
    assert result.status is Status.OK
    assert result.summary is not None
    assert result.summary.metrics["all_converged"] is True

    batch = simulate(scenario.formation, scenario.initial, scenario.timing)
    recorded = read_run(out / "bag")
    assert list(recorded.followers) == ["follower1", "follower2"]  # the scenario's order
    # rclpy's bytes (padding uninitialised) read a topic at a time, none left to the fallback.
    assert_decodes_as_rosbags(out / "bag")
    for trace in (batch.leader, *(f.car for f in batch.followers)):
        series = recorded.robots[trace.name]
        np.testing.assert_array_equal(np.rint(series.time * 1e9), np.rint(batch.time * 1e9))
    assert_postures_equal(batch, recorded)
    for name in ("params", "logs"):
        assert sorted(p.stem for p in (out / name).iterdir()) == sorted(
            s.name for s in node_specs(scenario, RunMode.LOCKSTEP))
    metrics = valid_document(out / "metrics.json")
    assert "latency" not in metrics  # lockstep has no wall-clock latency
    assert RunDirectory(out).scenario.read_text(encoding="utf-8") == scenario.text
    _report_and_info_read_the_bag_as_the_run_did(out, tmp_path / "report")


def _report_and_info_read_the_bag_as_the_run_did(run_dir: Path, report_dir: Path) -> None:
    """``fwds report`` on a run's bag writes the metrics the run wrote; ``fwds info`` counts
    what rosbags counts."""
    assert main(["report", str(run_dir / "bag"), "--out", str(report_dir)]) == EXIT_OK
    assert valid_document(report_dir / "metrics.json") == valid_document(run_dir / "metrics.json")
    with Reader(run_dir / "bag") as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert {t.name: t.count for t in bag_info(run_dir / "bag").topics} == counts


@pytest.mark.timeout(120)
def test_a_short_realtime_run_converges_and_reports_latency(tmp_path: Path) -> None:
    out = tmp_path / "run"
    process = start_run(short_scenario(tmp_path, "default", 8.0), out, "--mode", "realtime")
    output = finish(process, timeout=100)
    assert process.returncode == 0, output
    metrics = valid_document(out / "metrics.json")
    assert metrics["all_converged"] is True, output
    assert 7.0 < metrics["duration_s"] <= 8.5
    latency = metrics["latency"]
    assert latency["samples"] > 1000  # 8 s of the leader's 100 Hz and two followers' 50 Hz
    assert 0.0 < latency["p50_ms"] < latency["deadline_ms"] == pytest.approx(20.0)
    assert isinstance(metrics["missed_deadlines"], int)
    _report_and_info_read_the_bag_as_the_run_did(out, tmp_path / "report")


def _steps(contents: dict[str, list[int | None]], topic: str, dt: float) -> list[int]:
    return [step_of(s, dt) for s in contents[topic] if s is not None]


@pytest.mark.timeout(150)
def test_sigint_mid_run_leaves_a_bag_with_every_message_up_to_the_stop(tmp_path: Path) -> None:
    out = tmp_path / "run"
    # Long enough not to end by itself in the two seconds before the interrupt.
    process = start_run(short_scenario(tmp_path, "default", 120.0), out)
    output = interrupt(process, "nodes ready", 2.0)
    assert process.returncode == 128 + signal.SIGINT, output
    assert "stopped by SIGINT" in output
    assert processes_naming(str(out / "params")) == [], "the nodes outlived the run"

    bag = out / "bag"
    by_rosbags, by_mcap = read_with_rosbags(bag), read_with_mcap(bag)
    assert by_rosbags == by_mcap
    with Reader(bag) as reader:
        assert reader.message_count == by_rosbags.count() > 1000
    dt = 0.01
    stamps = by_rosbags.stamps
    last = {robot: max(_steps(stamps, odom_topic(robot), dt)) for robot in ROBOTS}
    assert max(last.values()) - min(last.values()) <= 1, last
    reached = min(last.values())
    assert 50 < reached < 12_000
    for robot in ROBOTS:
        # Every state and every command of every step, none missing, none twice.
        states = _steps(stamps, odom_topic(robot), dt)
        assert states == list(range(len(states))), robot
        commands = _steps(stamps, cmd_drive_topic(robot), dt)
        assert commands == list(range(len(commands))), robot
        assert len(commands) >= reached
    postures = _steps(stamps, LEADER_POSTURE_TOPIC, dt)
    assert postures == list(range(len(postures)))
    assert not (out / "metrics.json").exists()


@pytest.mark.timeout(120)
def test_a_node_that_dies_mid_run_fails_it_by_name_and_the_bag_stays_readable(
        tmp_path: Path) -> None:
    out = tmp_path / "run"
    process = start_run(short_scenario(tmp_path, "default", 120.0), out, "--layout", "per-node")
    output = kill_node(process, "nodes ready", 1.0, out / "params" / "car_follower2.yaml")
    assert process.returncode == 1, output
    assert "node car_follower2 was killed by signal 9" in output
    assert processes_naming(str(out / "params")) == []
    contents = read_with_rosbags(out / "bag")
    assert len(contents.stamps[odom_topic("follower2")]) > 10


@pytest.mark.timeout(60)
def test_a_node_refusing_its_parameters_fails_the_run_naming_it(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    scenario = load_scenario(short_scenario(tmp_path, "default", 2.0))
    nodes = [dataclasses.replace(spec, parameters={**spec.parameters, "gains.k_x": -1.0})
             if spec.name == "controller_follower1" else spec
             for spec in node_specs(scenario, RunMode.LOCKSTEP)]
    out = tmp_path / "run"
    result = run(scenario, RunOptions(out, RunMode.LOCKSTEP, domain(), layout=Layout.PER_NODE),
                 nodes)
    assert result.status is Status.FAILED
    printed = capfd.readouterr().err
    assert "node controller_follower1 exited with code 2" in printed
    assert "gains.k_x" in printed  # the node's own message, from its log
    params = yaml.safe_load((out / "params" / "controller_follower1.yaml").read_text())
    assert params["controller_follower1"]["ros__parameters"]["gains"]["k_x"] == -1.0
    with Reader(out / "bag") as reader:  # closed properly, whatever it holds
        assert reader.message_count >= 0
