"""Formation operations over DDS: the scenario's timeline applied by the controllers at the
exact step (lockstep equals batch), every change on /parameter_events in the bag, and a slot
set on a running controller through its parameter service, checked and applied."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_FAILED
from fwds_sim.wire.contract import PARAMETER_EVENTS_TOPIC
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import (
    ROOT,
    domain,
    finish,
    lockstep_equals_batch,
    start_run,
    wait_for_line,
)
from tests.support.metrics_support import valid_document

pytestmark = pytest.mark.dds

EVENTS = [{"t": 2.0, "slot": {"robot": "follower1", "distance": 2.6, "bearing_deg": -10.0}},
          {"t": 3.0, "gains": {"robot": "follower2", "k_x": 2.0, "k_psi": 6.0}},
          {"t": 4.0, "shape": {"kind": "column", "spacing": 1.9}},
          {"t": 5.0, "leader_profile": {"kind": "circle", "speed": 1.2, "radius": 7.0}}]


def _slot_changes(bag: Path, prefix: str = "slot.") -> list[tuple[str, int, dict[str, float]]]:
    """Each parameter event in the bag that changed a parameter named ``prefix...`` (a slot,
    by default): node, log time (ns), values."""
    changes = []
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.topic == PARAMETER_EVENTS_TOPIC]
        for connection, log_ns, raw in reader.messages(connections=wanted):
            event = cast(Any, TYPESTORE.deserialize_cdr(raw, connection.msgtype))
            values = {p.name: float(p.value.double_value) for p in event.changed_parameters
                      if p.name.startswith(prefix)}
            if values:
                changes.append((event.node, log_ns, values))
    return changes


@pytest.mark.timeout(180)
def test_lockstep_with_every_kind_of_event_equals_batch_and_records_each_change(
        tmp_path: Path) -> None:
    out = tmp_path / "run"
    lockstep_equals_batch(short_scenario(tmp_path, "default", 7.0, events=EVENTS), out)
    changes = _slot_changes(out / "bag")
    nodes = [node for node, _, _ in changes]
    assert nodes == ["/controller_follower1", "/controller_follower1", "/controller_follower2"]
    assert changes[0][2] == pytest.approx({"slot.distance": 2.6,
                                           "slot.bearing": math.radians(-10.0)})
    # Each change is logged at its step's sim time (within a step of it).
    assert [round(log_ns / 1e7) for _, log_ns, _ in changes] == pytest.approx(
        [200, 400, 400], abs=1)
    (retuned,) = _slot_changes(out / "bag", "gains.")
    assert retuned[0] == "/controller_follower2" and round(retuned[1] / 1e7) == pytest.approx(
        300, abs=1)
    assert retuned[2] == {"gains.k_x": 2.0, "gains.k_y": 4.0, "gains.k_psi": 6.0}
    metrics = valid_document(out / "metrics.json")
    assert [event["kind"] for event in metrics["events"]] == ["slot", "gains", "shape",
                                                              "leader_profile"]
    assert np.isfinite(metrics["events"][2]["followers"]["follower2"]["peak_position_error_m"])


def _param(*args: str, domain_id: int, timeout: float = 5.0) -> subprocess.CompletedProcess[str]:
    """``fwds param ARGS --domain-id N`` as a child process."""
    return subprocess.run([sys.executable, "-m", "fwds_bringup", "param", *args, "--domain-id",
                           str(domain_id), "--timeout", str(timeout)],
                          capture_output=True, text=True, timeout=60, cwd=ROOT, check=False)


@pytest.mark.timeout(240)
def test_fwds_param_moves_a_realtime_slot_and_retunes_refusing_bad_values_in_the_bag(
        tmp_path: Path) -> None:
    domain_id = domain()
    out = tmp_path / "run"
    process = start_run(short_scenario(tmp_path, "default", 30.0), out, "--mode", "realtime",
                        "--layout", "single", domain_id=domain_id)
    try:
        wait_for_line(process, "nodes ready", 90)
        node = "/controller_follower1"
        names = _param("list", node, domain_id=domain_id)
        assert names.returncode == 0, names.stderr
        assert {"slot.distance", "slot.bearing", "transition.distance_rate"} <= set(
            names.stdout.split())
        assert _param("get", node, "slot.distance", domain_id=domain_id).stdout.strip() == "1.9"
        negative = _param("set", node, "slot.distance", "-1.0", domain_id=domain_id)
        assert negative.returncode == EXIT_BAD_INPUT
        assert "slot.distance: a finite number > 0" in negative.stderr
        frozen = _param("set", node, "controller", "cascade", domain_id=domain_id)
        assert frozen.returncode == EXIT_BAD_INPUT and "read-only" in frozen.stderr
        zero = _param("set", node, "gains.k_y", "0", domain_id=domain_id)
        assert zero.returncode == EXIT_BAD_INPUT and "gains.k_y: a finite number > 0" in (
            zero.stderr)
        retuned = _param("set", node, "gains.k_y", "5.0", domain_id=domain_id)
        assert retuned.returncode == 0, retuned.stderr
        moved = _param("set", node, "slot.distance", "3.0", domain_id=domain_id)
        assert moved.returncode == 0, moved.stderr
        dump = _param("dump", node, domain_id=domain_id)
        assert dump.returncode == 0, dump.stderr
        dumped = yaml.safe_load(dump.stdout)
        assert dumped["controller_follower1"]["ros__parameters"]["slot.distance"] == 3.0
        nobody = _param("get", "/nobody", "x", domain_id=domain_id, timeout=1.0)
        assert nobody.returncode == EXIT_FAILED and "no node /nobody" in nobody.stderr
    finally:
        output = finish(process, timeout=120)
    assert process.returncode == 0, output
    changes = [values for name, _, values in _slot_changes(out / "bag") if name == node]
    assert changes == [{"slot.distance": 3.0}]
    assert [values for name, _, values in _slot_changes(out / "bag", "gains.")
            if name == node] == [{"gains.k_y": 5.0}]
    # The follower holds its new slot at the end: 3 m from the leader's front point.
    recorded = read_run(out / "bag")
    follower, leader = recorded.robots["follower1"], recorded.robots["leader"]
    at = np.searchsorted(leader.time, follower.time[-1]) - 1
    gap = math.hypot(follower.x[-1] - leader.x[at], follower.y[-1] - leader.y[at])
    assert gap == pytest.approx(3.0, abs=0.1)
    assert valid_document(out / "metrics.json")["followers"]["follower1"]["converged"]


def _controller_changes(bag: Path) -> list[tuple[str, str]]:
    """Each parameter event in the bag that set a ``controller``: node, law."""
    changes = []
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.topic == PARAMETER_EVENTS_TOPIC]
        for connection, _, raw in reader.messages(connections=wanted):
            event = cast(Any, TYPESTORE.deserialize_cdr(raw, connection.msgtype))
            changes += [(event.node, p.value.string_value) for p in event.changed_parameters
                        if p.name == "controller"]
    return changes


@pytest.mark.timeout(180)
def test_lockstep_with_a_law_switch_equals_batch_and_records_it(tmp_path: Path) -> None:
    events = [{"t": 2.0, "controller": {"robot": "follower1", "name": "cascade",
                                        "gains": {"k0": 2.0}}},
              {"t": 3.0, "gains": {"robot": "follower1", "lam": 1.5}}]
    bag = lockstep_equals_batch(short_scenario(tmp_path, "default", 5.0, events=events),
                                tmp_path / "run")
    assert _controller_changes(bag) == [("/controller_follower1", "cascade")]
    lam = [values for node, _, values in _slot_changes(bag, "gains.lam")]
    assert lam[-1] == {"gains.lam": 1.5}
