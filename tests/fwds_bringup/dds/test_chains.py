"""Chains over DDS: a follower that follows another follower reads that follower's posture
broadcast (its controller's, on /formation/<robot>/posture), in lockstep exactly as the batch
engine computes it, with a follows change at its step; in realtime the chain holds, and
``fwds param set ... follows`` re-chains a running follower, refusing a robot it cannot
follow."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import Reader

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.cli import EXIT_BAD_INPUT
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import load_scenario
from fwds_sim.wire.contract import RunMode, broadcast_topic
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import (
    ROOT,
    domain,
    finish,
    lockstep_equals_batch,
    start_run,
    wait_for_line,
)

pytestmark = pytest.mark.dds

SLOT = {"distance": 1.9, "bearing_deg": 0.0}
ROBOTS: dict[str, Any] = {
    "leader": {"initial": {"x": 2.0, "y": 1.0, "theta_deg": 30.0, "phi_deg": 5.74}},
    "follower1": {"follows": "leader", "slot": SLOT,
                  "initial": {"x": 0.5, "y": 0.2, "theta_deg": 20.0, "phi_deg": 0.0}},
    "follower2": {"follows": "follower1", "slot": SLOT,
                  "initial": {"x": -1.2, "y": -0.5, "theta_deg": 10.0, "phi_deg": 0.0}},
    "follower3": {"follows": "follower1", "slot": {"distance": 1.9, "bearing_deg": 45.0},
                  "initial": {"x": -0.8, "y": 1.2, "theta_deg": 10.0, "phi_deg": 0.0}},
}
EVENTS = [{"t": 3.0, "follows": {"robot": "follower3", "follows": "follower2"}}]


def _messages(bag: Path, topic: str) -> int:
    with Reader(bag) as reader:
        return sum(c.msgcount for c in reader.connections if c.topic == topic)


@pytest.mark.timeout(180)
def test_lockstep_on_a_chain_with_a_follows_change_equals_batch(tmp_path: Path) -> None:
    bag = lockstep_equals_batch(short_scenario(tmp_path, "default", 5.0, robots=ROBOTS,
                                               events=EVENTS), tmp_path / "run")
    steps = 501  # samples of 5 s at dt = 0.01 s
    assert _messages(bag, broadcast_topic("follower1")) == steps
    assert _messages(bag, broadcast_topic("follower2")) == steps
    assert _messages(bag, broadcast_topic("follower3")) == 0


@pytest.mark.timeout(180)
def test_a_realtime_chain_holds_each_slot_behind_the_robot_followed(tmp_path: Path) -> None:
    robots = {name: dict(robot) for name, robot in ROBOTS.items()}
    robots["follower3"]["follows"] = "follower2"
    scenario = load_scenario(short_scenario(tmp_path, "default", 16.0, robots=robots))
    out = tmp_path / "run"
    result = run(scenario, RunOptions(out, RunMode.REALTIME, domain(), layout=Layout.SINGLE))
    assert result.status is Status.OK
    recorded = read_run(out / "bag")
    for name, ahead in (("follower1", "leader"), ("follower2", "follower1"),
                        ("follower3", "follower2")):
        follower, followed = recorded.robots[name], recorded.robots[ahead]
        at = np.searchsorted(followed.time, follower.time[-1]) - 1
        gap = math.hypot(follower.x[-1] - followed.x[at], follower.y[-1] - followed.y[at])
        assert gap == pytest.approx(1.9, abs=0.15), name


def _gap(bag: Path, name: str, ahead: str, t: float) -> float:
    """How far ``name`` is at time ``t`` (s) from where ``ahead`` was then (m)."""
    recorded = read_run(bag)
    follower, followed = recorded.robots[name], recorded.robots[ahead]
    k = np.searchsorted(follower.time, t)
    at = np.searchsorted(followed.time, follower.time[k]) - 1
    return math.hypot(follower.x[k] - followed.x[at], follower.y[k] - followed.y[at])


@pytest.mark.timeout(240)
def test_fwds_param_re_chains_a_running_follower_and_refuses_a_robot_it_cannot_follow(
        tmp_path: Path) -> None:
    domain_id = domain()
    # A follows event makes follower2 one it may follow; at 29 s, after the check below.
    late = [{"t": 29.0, "follows": {"robot": "follower3", "follows": "follower2"}}]
    out = tmp_path / "run"
    process = start_run(short_scenario(tmp_path, "default", 30.0, robots=ROBOTS, events=late),
                        out,
                        "--mode", "realtime", "--layout", "single", domain_id=domain_id)

    def param(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "fwds_bringup", "param", *args,
                               "--domain-id", str(domain_id), "--timeout", "5"],
                              capture_output=True, text=True, timeout=60, cwd=ROOT,
                              check=False)

    try:
        wait_for_line(process, "nodes ready", 90)
        node = "/controller_follower3"
        leader = param("set", node, "follows", "leader")
        assert leader.returncode == EXIT_BAD_INPUT
        assert "follows: one of follower1, follower2, not 'leader'" in leader.stderr
        moved = param("set", node, "follows", "follower2")
        assert moved.returncode == 0, moved.stderr
    finally:
        output = finish(process, timeout=120)
    assert process.returncode == 0, output
    # Its slot kept its numbers, now behind follower2.
    assert _gap(out / "bag", "follower3", "follower2", 27.0) == pytest.approx(1.9, abs=0.15)


@pytest.mark.timeout(180)
def test_lockstep_on_a_chain_over_an_impaired_link_equals_batch(tmp_path: Path) -> None:
    # follower2's link carries follower1's broadcast: delayed, lossy, reordered.
    links = {"followers": {"follower2": {"posture": {
        "delay": 0.05, "loss": 0.1, "reorder": {"probability": 0.1, "delay": 0.02},
        "seed": 3}}}}
    bag = lockstep_equals_batch(short_scenario(tmp_path, "default", 5.0, robots=ROBOTS,
                                               links=links), tmp_path / "run")
    assert _messages(bag, "/follower2/leader_posture") > 0
