"""Only the real leader (docs/security.md): an intruder in the run's domain forging the leader's
posture, a car's commands or the clock, over DDS.

In lockstep with all three intruders the trajectories equal the batch run to 1e-9 m, every
forged message is in the bag and counted as refused, and each conflict is reported; in
realtime a follower holds still while the forger is there (``hold``, the default) and
resumes after it leaves, or follows the leader as if it were not there (``ignore``).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.cli import EXIT_OK, main
from fwds_bringup.dds.env import child_environment
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import simulate
from fwds_kinematics.leader_input import STOP_TIME
from fwds_sim.ros.origin import UNKNOWN_NODE
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    START_TOPIC,
    Mode,
    RunMode,
    broadcast_topic,
    car_status_name,
    cmd_drive_topic,
    controller_status_name,
    driver_status_name,
)
from fwds_sim.wire.errors import RejectReason, reason_key
from fwds_sim.wire.origin import CONFLICT_KEY, parse_conflicts
from fwds_sim.wire.status import StatusFields, parse_diagnostic_array
from fwds_sim.wire.time import NS_PER_S, from_time
from tests.support.bringup_support import short_scenario
from tests.support.cdr_support import TYPESTORE
from tests.support.dds_support import ROOT, assert_postures_equal, domain
from tests.support.intruder import NODE_NAME
from tests.support.metrics_support import valid_document

pytestmark = pytest.mark.dds  # every test runs the stack over DDS

FOLLOWERS = ("follower1", "follower2")
INTRUDER = f"/{NODE_NAME}"
REFUSED = reason_key(RejectReason.FOREIGN_PUBLISHER)
REPORT_WITHIN = 1.0
"""The issue's bound (s) from a forger's appearance to the conflict in the statuses."""


@contextmanager
def _intruders(domain_id: int, *kinds: str, after: float = 0.0, length: float = 600.0,
               copies: int = 1) -> Iterator[list[subprocess.Popen[str]]]:
    """``tests.support.intruder`` of each kind in ``domain_id`` (each forging ``copies`` a
    message it sees), stopped on the way out."""
    env = child_environment(os.environ, domain_id)
    processes = [subprocess.Popen(
        [sys.executable, "-m", "tests.support.intruder", kind, "--after", str(after),
         "--for", str(length), "--copies", str(copies)], stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, env=env, cwd=ROOT) for kind in kinds]
    try:
        yield processes
    finally:
        for process in processes:
            process.terminate()
        for process in processes:
            process.wait(timeout=30)


def _forged(process: subprocess.Popen[str]) -> int:
    """How many messages an ended intruder forged (its last line says)."""
    output = process.communicate(timeout=30)[0]
    said = re.search(r"^left at \S+ after forging (\d+)$", output, re.MULTILINE)
    assert said is not None, output
    return int(said.group(1))


def _window(process: subprocess.Popen[str]) -> tuple[float, float, float]:
    """When (wall time, s) an ended intruder's publisher appeared, when it was about to go,
    and when its node was gone."""
    output = process.communicate(timeout=30)[0]
    times = {line.split(" at ")[0]: float(line.split(" at ")[1].split()[0])
             for line in output.splitlines() if " at " in line}
    assert {"intruding", "leaving", "left"} <= set(times), output
    return times["intruding"], times["leaving"], times["left"]


def _statuses(bag: Path) -> list[tuple[int, StatusFields]]:
    """Every status on /diagnostics with its log time (ns)."""
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == DIAGNOSTICS_TOPIC]
        return [(log_ns, status) for _, log_ns, raw in reader.messages(connections=connections)
                for status in parse_diagnostic_array(raw)[1]]


def _of(statuses: list[tuple[int, StatusFields]], name: str) -> list[tuple[int, dict[str, str]]]:
    return [(log_ns, dict(s.values)) for log_ns, s in statuses if s.name == name]


LANDED = 10
"""The fewest forgeries of each kind a lockstep run must have received (and refused) for the
test to say anything."""

def _counts(bag: Path) -> dict[str, int]:
    with Reader(bag) as reader:
        return {c.topic: c.msgcount for c in reader.connections}


def _forged_lockstep(tmp_path: Path, seconds: float, copies: int = 1) -> list[int]:
    """A lockstep run of the default scenario (``leader_conflict: ignore``) with a forger of
    the posture, follower1's commands and the clock (each ``copies`` a message seen), which
    equals the batch run as if none were there; how many each forged."""
    scenario = load_scenario(short_scenario(tmp_path, "default", seconds,
                                            leader_conflict="ignore"))
    domain_id = domain()
    with _intruders(domain_id, "posture", "command:follower1", "clock",
                    copies=copies) as intruders:
        result = run(scenario, RunOptions(tmp_path / "run", RunMode.LOCKSTEP, domain_id,
                                            figures=False))
    assert result.status is Status.OK
    batch = simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    assert_postures_equal(batch, read_run(tmp_path / "run" / "bag"))
    return [_forged(p) for p in intruders]


@pytest.mark.timeout(180)
def test_lockstep_refuses_forged_postures_commands_and_clock_and_equals_the_batch_run(
        tmp_path: Path) -> None:
    # The forgers race a run of under a second: one that starts too late forges or lands
    # nothing (seen in CI), and such a run says nothing of the receivers, so it is run again,
    # at most twice. Every run equals the batch run (_forged_lockstep asserts it).
    for attempt in range(3):
        folder = tmp_path / f"attempt{attempt}"
        folder.mkdir()
        forged = _forged_lockstep(folder, 5.0)
        bag = folder / "run" / "bag"
        scenario = load_scenario(folder / "default.yaml")
        # Every forged message the recorder got is in the bag beside the real ones ...
        steps = scenario.timing.steps + 1
        counts = _counts(bag)
        in_bag = {topic: counts[topic] - steps
                  for topic in (LEADER_POSTURE_TOPIC, cmd_drive_topic("follower1"))}
        if (min(forged) > 100 and all(n >= LANDED for n in in_bag.values())
                and counts[CLOCK_TOPIC] >= steps + LANDED):
            break
    assert min(forged) > 100  # each forged most of the run's steps
    # A forger copies each real message it sees and lags the run by what its own executor
    # keeps up with: how many of its copies land before the run ends varies (86 to 400 of
    # 501), and each that landed must have been refused (below).
    assert all(n >= LANDED for n in in_bag.values()), in_bag
    assert counts[CLOCK_TOPIC] >= steps + LANDED
    # ... and each receiver refused it, counted under its own reason, and said who sent it.
    statuses = _statuses(bag)
    # A receiver refuses no more than its forger sent (it may refuse fewer: a burst of
    # forgeries can overrun its keep-last history before it takes them, neither obeyed nor
    # counted); that it refused no real message is the equality to the batch run.
    sent = dict(zip((LEADER_POSTURE_TOPIC, cmd_drive_topic("follower1"), CLOCK_TOPIC), forged,
                    strict=True))
    for name, topic in (*((controller_status_name(f), LEADER_POSTURE_TOPIC) for f in FOLLOWERS),
                        (car_status_name("follower1"), cmd_drive_topic("follower1")),
                        (driver_status_name("leader"), CLOCK_TOPIC)):
        values = _of(statuses, name)
        refused = int(values[-1][1].get(REFUSED, "0"))
        assert LANDED <= refused <= sent[topic], (name, refused, sent[topic])
        conflicts = [c for _, v in values for c in parse_conflicts(v)]
        # DDS may show the forger's endpoint before the graph names its node: unnamed at
        # first, then the intruder, and nothing else.
        assert conflicts and {c.topic for c in conflicts} == {topic}
        assert {c.node for c in conflicts} - {UNKNOWN_NODE} == {INTRUDER}, conflicts
        named = {c.gid for c in conflicts if c.node == INTRUDER}
        assert {c.gid for c in conflicts} == named, conflicts
    # The recorder noted the three forgers, and no other publisher the run did not start.
    metrics = valid_document(folder / "run" / "metrics.json")
    unexpected = {(p["topic"], p["node"]) for p in metrics["publishers"] if not p["expected"]}
    assert unexpected == {(LEADER_POSTURE_TOPIC, INTRUDER), (CLOCK_TOPIC, INTRUDER),
                          (cmd_drive_topic("follower1"), INTRUDER)}
    assert metrics["unexpected_publishers"] == 3


@pytest.mark.timeout(180)
def test_lockstep_refuses_a_forged_follower_broadcast_and_equals_the_batch_run(
        tmp_path: Path) -> None:
    # follower2 follows follower1: follower1's broadcast is guarded as the leader's posture.
    document = yaml.safe_load(resolve("default").read_text(encoding="utf-8"))
    robots = document["robots"]
    robots["follower2"] = {**robots["follower2"], "follows": "follower1",
                           "slot": {"distance": 1.9, "bearing_deg": 0.0}}
    scenario = load_scenario(short_scenario(tmp_path, "default", 4.0, robots=robots,
                                            leader_conflict="ignore"))
    domain_id = domain()
    with _intruders(domain_id, "posture:follower1") as intruders:
        result = run(scenario, RunOptions(tmp_path / "run", RunMode.LOCKSTEP, domain_id,
                                            figures=False))
    assert result.status is Status.OK
    batch = simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    bag = tmp_path / "run" / "bag"
    assert_postures_equal(batch, read_run(bag))
    assert _forged(intruders[0]) >= LANDED
    values = _of(_statuses(bag), controller_status_name("follower2"))
    assert int(values[-1][1].get(REFUSED, "0")) >= LANDED
    conflicts = {(c.topic, c.node) for _, v in values for c in parse_conflicts(v)}
    assert (broadcast_topic("follower1"), INTRUDER) in conflicts


@pytest.mark.timeout(180)
def test_a_lockstep_run_flooded_with_forgeries_loses_no_step_and_equals_the_batch_run(
        tmp_path: Path) -> None:
    # Twenty forgeries of each message: a receiver that kept only its last few samples would
    # lose the real one under them, and the run would stall waiting for it.
    assert min(_forged_lockstep(tmp_path, 3.0, copies=20)) > 100


def _realtime(tmp_path: Path, conflict: str, after: float, length: float,
              duration: float) -> tuple[Path, tuple[float, float, float]]:
    """A realtime run of the default scenario with a posture forger; the run's folder and
    the forger's window (wall time, s)."""
    path = short_scenario(tmp_path, "default", duration, leader_conflict=conflict)
    domain_id = domain()
    with _intruders(domain_id, "posture", after=after, length=length) as (intruder,):
        result = run(load_scenario(path), RunOptions(tmp_path / "run", RunMode.REALTIME,
                                                     domain_id, figures=False))
        assert result.status is Status.OK
    return tmp_path / "run", _window(intruder)


@pytest.mark.timeout(180)
def test_realtime_followers_hold_still_while_a_forger_is_there_and_resume_after(
        tmp_path: Path) -> None:
    out, (appeared, leaving, left) = _realtime(tmp_path, "hold", after=3.0, length=3.0,
                                               duration=16.0)
    bag = out / "bag"
    run_data = read_run(bag)
    statuses = _statuses(bag)
    for follower in FOLLOWERS:
        values = _of(statuses, controller_status_name(follower))
        reported = [log_ns / 1e9 for log_ns, v in values if CONFLICT_KEY in v]
        assert reported, follower
        # Reported within the bound of the forger's appearance, and only while it was there.
        assert appeared <= reported[0] <= appeared + REPORT_WITHIN, (follower, reported[0])
        assert reported[-1] <= left + REPORT_WITHIN
        held = [log_ns / 1e9 for log_ns, v in values if v["mode"] == Mode.LEADER_CONFLICT]
        assert held and held[0] <= appeared + REPORT_WITHIN
        # Stopped once the stop is over, while the forger was there. The statuses' log times
        # are no earlier than the statuses, and a realtime car stamps its state with the time
        # it was in.
        series = run_data.robots[follower]
        wall = series.time + _start_s(bag)
        stopped = (wall > held[0] + STOP_TIME + 0.1) & (wall < leaving)
        assert stopped.any() and np.abs(series.speed[stopped]).max() < 0.02, follower
        # Tracking again after it left, and back in the slot by the end.
        assert values[-1][1]["mode"] == Mode.TRACKING
        moving = wall > left + REPORT_WITHIN + 0.5
        assert np.abs(series.speed[moving]).max() > 0.5
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["all_converged"] is True
    assert metrics["unexpected_publishers"] == 1


def _start_s(bag: Path) -> float:
    """The wall time (s) the run started at: its start message's stamp, the origin of the
    run data's times."""
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == START_TOPIC]
        for _, _, raw in reader.messages(connections=connections):
            header: Any = TYPESTORE.deserialize_cdr(raw, "std_msgs/msg/Header")
            return from_time(header.stamp) / NS_PER_S
    msg = "no start message"
    raise AssertionError(msg)


@pytest.mark.timeout(180)
def test_realtime_followers_ignoring_a_forger_converge_as_without_it(tmp_path: Path) -> None:
    out, _ = _realtime(tmp_path, "ignore", after=0.0, length=600.0, duration=10.0)
    metrics = json.loads((out / "metrics.json").read_text())
    assert main(["sim", str(tmp_path / "default.yaml"), "--out", str(tmp_path / "sim"),
                 "--no-figures"]) == EXIT_OK
    clean = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert metrics["all_converged"] is True
    for follower in FOLLOWERS:
        entry, alone = metrics["followers"][follower], clean["followers"][follower]
        # Obeyed, the shadowing leader made follower1 take 20.6 s instead of 3.3 s, at up to
        # 2.9 m/s instead of 0.75: here as in the batch run, give or take realtime's timing
        # (a loaded machine's latency delays the convergence by seconds; the start's timing
        # moves the first transient's peak speed, seen at 1.59 m/s against the batch's 1.33).
        assert entry["max_abs_nu"] <= 1.3 * alone["max_abs_nu"] + 0.1, entry
        assert entry["rms_position_error_m"] <= 1.5 * alone["rms_position_error_m"] + 0.05
        assert entry["final_position_error_m"] < clean["threshold_m"], entry
    statuses = _statuses(out / "bag")
    for follower in FOLLOWERS:
        values = _of(statuses, controller_status_name(follower))
        assert int(values[-1][1].get(REFUSED, "0")) > 100
        assert Mode.LEADER_CONFLICT not in {v["mode"] for _, v in values}
        assert any(CONFLICT_KEY in v for _, v in values)
