"""``fwds run --hosts per-robot``: each robot's nodes in a network namespace of their own, DDS
over UDP on veths to a bridge. Lockstep equals the batch run; the namespaces go with the run,
and a run removes what a killed run into the same directory left. Needs root, as CI has."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.dds.hosts import create, namespaces, remove, require_root
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.hosts import host_plan, run_id
from fwds_bringup.launch.params import node_specs
from fwds_bringup.scenario.scenario import load_scenario
from fwds_kinematics.batch import simulate
from fwds_kinematics.errors import ConfigError
from fwds_sim.wire.contract import RunMode
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import after_line, domain, finish, start_run
from tests.support.metrics_support import valid_document

pytestmark = pytest.mark.dds


def _ours(out: Path) -> list[str]:
    return [n for n in namespaces() if n.startswith(f"fwds-{run_id(out)}-")]


@pytest.mark.timeout(150)
def test_lockstep_across_hosts_equals_the_batch_run_and_leaves_no_namespace(
        tmp_path: Path) -> None:
    scenario = load_scenario(short_scenario(tmp_path, "default", 3.0))
    out = tmp_path / "run"
    # A killed run into the same directory left its namespaces: this run removes them.
    out.mkdir()
    create(host_plan(scenario, node_specs(scenario, RunMode.LOCKSTEP), run_id(out)))
    assert _ours(out)
    result = run(scenario, out, RunMode.LOCKSTEP, domain(), overwrite=True, figures=False,
                 hosts=True)
    assert result.status is Status.OK
    assert _ours(out) == []
    batch = simulate(scenario.formation, scenario.initial, scenario.timing)
    recorded = read_run(out / "bag")
    for trace in (batch.leader, *(f.car for f in batch.followers)):
        series = recorded.robots[trace.name]
        for axis in ("x", "y", "theta", "phi"):
            np.testing.assert_allclose(getattr(series, axis), getattr(trace.posture, axis),
                                       rtol=0, atol=1e-9)
    # Each node ran in its host's namespace, on its host's profile.
    profiles = sorted(p.stem for p in (out / "hosts").glob("*.xml"))
    assert profiles == ["base", "follower1", "follower2", "leader"]


@pytest.mark.timeout(150)
def test_a_realtime_run_across_hosts_converges_and_a_sigterm_removes_the_hosts(
        tmp_path: Path) -> None:
    path = short_scenario(tmp_path, "default", 6.0)
    out = tmp_path / "run"
    process = start_run(path, out, "--mode", "realtime", "--hosts", "per-robot",
                        "--no-figures")
    output = finish(process, timeout=120)
    assert process.returncode == 0, output
    metrics = valid_document(out / "metrics.json")
    assert metrics["all_converged"] is True, output
    latency = metrics["latency"]
    assert latency["samples"] > 500 and 0.0 < latency["p50_ms"] <= latency["p99_ms"]
    assert _ours(out) == []
    # Stopped mid-run, it still takes its hosts away (and keeps its bag).
    process = start_run(short_scenario(tmp_path, "default", 30.0), out, "--mode", "realtime",
                        "--hosts", "per-robot", "--no-figures", "--overwrite")
    output = after_line(process, "running", 1.0, lambda: process.send_signal(signal.SIGTERM))
    assert process.returncode == 128 + signal.SIGTERM, output
    assert _ours(out) == []
    assert read_run(out / "bag").robots["leader"].time.size > 0


def test_without_root_a_host_run_is_refused_as_bad_input() -> None:
    with pytest.raises(ConfigError, match="root"):
        require_root(1000)
    require_root(0)


def _python_in(namespace: str, code: str) -> subprocess.Popen[str]:
    return subprocess.Popen(["ip", "netns", "exec", namespace, sys.executable, "-c", code],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_the_hosts_reach_each_other_and_nothing_else(tmp_path: Path) -> None:
    scenario = load_scenario(short_scenario(tmp_path, "default", 1.0))
    plan = host_plan(scenario, node_specs(scenario, RunMode.LOCKSTEP), run_id(tmp_path))
    create(plan)
    try:
        base, leader = plan.hosts[0], plan.hosts[1]
        routes = subprocess.run(["ip", "-n", base.namespace, "route"], capture_output=True,
                                text=True, check=True).stdout
        assert "default" not in routes and routes.count("\n") == 1  # its /24, nothing else
        listener = _python_in(leader.namespace, (
            "import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); "
            f"s.bind(('{leader.address}', 9999)); s.settimeout(10); "
            "print(s.recvfrom(64)[0].decode())"))
        time.sleep(0.5)
        sender = _python_in(base.namespace, (
            "import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); "
            f"s.sendto(b'over the bridge', ('{leader.address}', 9999))"))
        assert sender.wait(10) == 0
        assert listener.communicate(timeout=15)[0].strip() == "over the bridge"
        # An address outside the run's subnet has no route: refused before anything is sent.
        outside = _python_in(base.namespace, (
            "import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); "
            "s.sendto(b'x', ('192.0.2.1', 9999))"))
        _, error = outside.communicate(timeout=10)
        assert outside.returncode != 0 and "unreachable" in error
    finally:
        remove(plan.namespaces)
    assert not [n for n in namespaces() if n.startswith(f"fwds-{plan.run_id}-")]
