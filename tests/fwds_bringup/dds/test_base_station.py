"""``fwds base-station``: a run's nodes started by hand from the plan ``fwds run --dry-run`` prints
(each command with its host's environment, as docs/deploy.md says), the base station
recording and opening the gate. On loopback in lockstep it equals the batch run; across the
namespaces of a host plan, in realtime, it converges."""

from __future__ import annotations

import os
import signal
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.cli import EXIT_BAD_INPUT, main
from fwds_bringup.dds.hosts import create, remove
from fwds_bringup.launch.graph import RECORDER
from fwds_bringup.launch.hosts import host_plan, run_id
from fwds_bringup.launch.params import node_specs
from fwds_bringup.scenario.scenario import load_scenario
from fwds_kinematics.batch import simulate
from fwds_sim.wire.contract import RunMode
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import assert_postures_equal, domain, finish
from tests.support.metrics_support import valid_document

pytestmark = pytest.mark.dds


@dataclass
class _Host:
    """One host of a dry run's plan: its environment and each of its nodes' command."""

    env: dict[str, str] = field(default_factory=dict)
    commands: dict[str, list[str]] = field(default_factory=dict)


def _plan(text: str) -> dict[str, _Host]:
    hosts: dict[str, _Host] = {}
    host = _Host()
    for line in text.splitlines():
        if line.startswith("host "):
            host = hosts.setdefault(line.split()[1], _Host())
        elif line.startswith("  env: "):
            host.env = dict(item.split("=", 1) for item in line[len("  env: "):].split())
        elif line.startswith("  ") and ": " in line:
            node, command = line.strip().split(": ", 1)
            host.commands[node] = command.split()
    return hosts


def _start(hosts: dict[str, _Host], logs: Path, namespaces: dict[str, str] | None = None
           ) -> tuple[subprocess.Popen[str], list[subprocess.Popen[bytes]]]:
    """Every command of the plan, each in its host's environment (and namespace): the base
    station's ``fwds base-station``, and the nodes."""
    logs.mkdir()
    base: subprocess.Popen[str] | None = None
    nodes = []
    for name, host in hosts.items():
        enter = [] if namespaces is None else ["ip", "netns", "exec", namespaces[name]]
        env = os.environ | host.env
        for node, command in host.commands.items():
            if node == RECORDER:
                base = subprocess.Popen([*enter, *command], stdout=subprocess.PIPE,
                                        stderr=subprocess.STDOUT, text=True, env=env)
            else:
                with (logs / f"{node}.log").open("wb") as log:
                    nodes.append(subprocess.Popen([*enter, *command], stdout=log,
                                                  stderr=subprocess.STDOUT, env=env))
    assert base is not None
    return base, nodes


def _stop(nodes: list[subprocess.Popen[bytes]]) -> None:
    for node in nodes:
        node.send_signal(signal.SIGINT)
    for node in nodes:
        try:
            node.wait(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()


@pytest.mark.timeout(150)
def test_nodes_started_from_the_dry_run_plan_with_fwds_base_equal_the_batch_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = short_scenario(tmp_path, "default", 2.0)
    plan = tmp_path / "plan"
    assert main(["run", str(path), "--out", str(plan), "--dry-run",
                 "--domain-id", str(domain())]) == 0
    hosts = _plan(capsys.readouterr().out)
    base, nodes = _start(hosts, tmp_path / "logs")
    try:
        output = finish(base, timeout=120)
    finally:
        _stop(nodes)
    assert base.returncode == 0, output
    assert "fwds base-station: default, lockstep" in output
    scenario = load_scenario(path)
    batch = simulate(scenario.formation, scenario.initial, scenario.timing)
    recorded = read_run(plan / "run" / "bag")
    assert_postures_equal(batch, recorded)


@pytest.mark.timeout(150)
def test_across_hosts_the_plans_commands_and_fwds_base_make_a_run_that_converges(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = short_scenario(tmp_path, "default", 6.0)
    plan = tmp_path / "plan"
    assert main(["run", str(path), "--out", str(plan), "--dry-run", "--mode", "realtime",
                 "--hosts", "per-robot", "--domain-id", str(domain())]) == 0
    hosts = _plan(capsys.readouterr().out)
    scenario = load_scenario(path)
    # What the machines would be: the namespaces the plan's profiles were written for.
    network = host_plan(scenario, node_specs(scenario, RunMode.REALTIME), run_id(plan))
    create(network)
    try:
        base, nodes = _start(hosts, tmp_path / "logs",
                             {h.name: h.namespace for h in network.hosts})
        try:
            output = finish(base, timeout=120)
        finally:
            _stop(nodes)
    finally:
        remove(network.namespaces)
    assert base.returncode == 0, output
    metrics = valid_document(plan / "run" / "metrics.json")
    assert metrics["all_converged"] is True, output
    assert metrics["latency"]["samples"] > 500


@pytest.mark.parametrize(("args", "named"), [
    (["--profile", "p.xml"], "--network"),
    (["--network", "10.0.0.0/24"], "--network"),
    (["--profile", "p.xml", "--network", "8.8.8.0/24"], "--network"),
    (["--profile", "p.xml", "--network", "10.0.0.0/8"], "--network"),
    (["--history-depth", "none"], "--history-depth"),
])
def test_a_bad_base_station_option_exits_2_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], named: str) -> None:
    assert main(["base-station", "default", "--out", str(tmp_path / "run"), "--domain-id", "7",
                 *args]) == EXIT_BAD_INPUT
    assert named in capsys.readouterr().err
