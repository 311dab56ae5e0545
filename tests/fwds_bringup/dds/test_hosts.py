"""``fwds run --hosts per-robot``: each robot's nodes in a network namespace of their own, DDS
over UDP on veths to a bridge. Lockstep equals the batch run; the namespaces go with the run,
and a run removes what a killed run into the same directory left. Needs root, as CI has."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.bag.keys import NETWORK_KEY
from fwds_bringup.bag.reader import read_bag
from fwds_bringup.cli import EXIT_BAD_INPUT, main
from fwds_bringup.dds.hosts import apply_faults, create, namespaces, remove, require_root
from fwds_bringup.launch.graph import robot_names
from fwds_bringup.launch.hosts import Discovery, PacketFaults, host_plan, run_id
from fwds_bringup.launch.params import node_specs
from fwds_bringup.scenario.scenario import load_scenario
from fwds_kinematics.batch import simulate
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.leader_input import STALE_TIMEOUT
from fwds_sim.wire.contract import START_TOPIC, Mode, RunMode
from fwds_sim.wire.time import header_stamp_ns
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import (
    after_line,
    assert_postures_equal,
    finish,
    start_run,
    wait_for_line,
)
from tests.support.metrics_support import valid_document

pytestmark = pytest.mark.dds


def _ours(out: Path) -> list[str]:
    return [n for n in namespaces() if n.startswith(f"fwds-{run_id(out)}-")]


@pytest.mark.timeout(150)
@pytest.mark.parametrize("discovery", list(Discovery))
def test_lockstep_across_hosts_equals_the_batch_run_and_leaves_no_namespace(
        tmp_path: Path, discovery: Discovery) -> None:
    path = short_scenario(tmp_path, "default", 3.0)
    scenario = load_scenario(path)
    out = tmp_path / "run"
    # A killed run into the same directory left its namespaces: this run removes them.
    out.mkdir()
    create(host_plan(scenario, node_specs(scenario, RunMode.LOCKSTEP), run_id(out)))
    assert _ours(out)
    # A process of its own, as `fwds run` is: Fast DDS reads its profile once per process.
    process = start_run(path, out, "--hosts", "per-robot", "--discovery", discovery.value,
                        "--overwrite", "--no-figures")
    output = finish(process, timeout=120)
    assert process.returncode == 0, output
    assert f"4 hosts, {discovery.value} discovery" in output
    assert _ours(out) == []
    batch = simulate(scenario.formation, scenario.initial, scenario.timing)
    recorded = read_run(out / "bag")
    assert_postures_equal(batch, recorded)
    # Each node ran in its host's namespace, on its host's profile.
    profiles = sorted(p.stem for p in (out / "hosts").glob("*.xml"))
    server = ["discovery_server"] if discovery is Discovery.SERVER else []
    assert profiles == sorted(["base", "follower1", "follower2", "leader", "fwds_recorder",
                               *server])
    if server:
        log = (out / "logs" / "discovery_server.log").read_text()
        assert "Server is running" in log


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


@pytest.mark.timeout(150)
def test_20_percent_loss_on_one_followers_link_converges_and_shows_in_the_metrics(
        tmp_path: Path) -> None:
    out = tmp_path / "run"
    seconds = 8.0
    process = start_run(short_scenario(tmp_path, "default", seconds), out, "--mode",
                        "realtime", "--hosts", "per-robot", "--link-loss", "follower1=0.2",
                        "--no-figures")
    output = finish(process, timeout=120)
    assert process.returncode == 0, output
    metrics = valid_document(out / "metrics.json")
    assert metrics["all_converged"] is True, output
    header = yaml.safe_load(read_bag(out / "bag").custom_data[NETWORK_KEY])
    assert header["faults"]["loss"] == {"follower1": 0.2}
    # Read best effort, late samples are not waited for: the latency stays low, and what the
    # link lost is missing from the recording (the leader's 100 Hz and two followers' 50 Hz
    # commands, a fifth of follower1's lost on the way to the base station).
    latency = metrics["latency"]
    assert latency["p99_ms"] < latency["deadline_ms"], latency
    expected = seconds * (100 + 2 * 50)
    assert 0.8 * expected < latency["samples"] < 0.98 * expected, latency


def _stale_at(log: Path, start_ns: int) -> list[float]:
    """When (s after the start) the controller whose log this is went on stale input."""
    times = []
    for line in log.read_text().splitlines():
        if "mode: stale input" in line:
            stamp = line.split("]")[1].strip(" [")
            times.append(float(stamp) - start_ns / 1e9)
    return times


@pytest.mark.timeout(150)
def test_a_5_s_link_outage_is_stale_input_a_stop_and_a_reconvergence(tmp_path: Path) -> None:
    out = tmp_path / "run"
    process = start_run(short_scenario(tmp_path, "default", 14.0), out, "--mode", "realtime",
                        "--hosts", "per-robot", "--link-outage", "follower1=4:9",
                        "--no-figures")
    output = finish(process, timeout=120)
    assert process.returncode == 0, output
    run_data = read_run(out / "bag")
    header = yaml.safe_load(read_bag(out / "bag").custom_data[NETWORK_KEY])
    assert header["faults"]["outage"] == {"follower1": [4.0, 9.0]}
    start_ns = _start_stamp(out)
    # Stale within the deadline: no posture for 0.5 s (its log says when: the bag lost what
    # the link could not carry).
    (first, *_) = _stale_at(out / "logs" / "controller_follower1.log", start_ns)
    assert 4.0 + STALE_TIMEOUT - 0.05 <= first <= 4.0 + STALE_TIMEOUT + 0.2, output
    # Stopped: what it sent during the outage is lost (read best effort), but from its last
    # state before to its first after, a car that kept going at 0.75 m/s would have covered
    # 3.75 m; one that stopped covers what it drove before it went stale and while braking.
    robot = run_data.robots["follower1"]
    before, after = np.flatnonzero(robot.time < 4.0)[-1], np.flatnonzero(robot.time > 9.0)[0]
    covered = np.hypot(robot.x[after] - robot.x[before], robot.y[after] - robot.y[before])
    assert covered < 1.0, covered
    status = run_data.followers["follower1"]
    resumed = [t for t, m in zip(status.time, status.mode, strict=True)
               if t > 9.0 and m == Mode.TRACKING]
    assert resumed and resumed[0] < 10.0
    assert status.position_error[-1] < 0.05  # re-converged
    other = run_data.followers["follower2"]
    assert Mode.STALE_INPUT not in [m for t, m in zip(other.time, other.mode, strict=True)
                                    if t > 0.5]


def _start_stamp(out: Path) -> int:
    """The realtime run's start stamp (ns, wall time) from its bag."""
    (start,) = [m.raw for m in read_bag(out / "bag").messages if m.topic == START_TOPIC]
    return header_stamp_ns(start)


def test_loss_and_rate_are_the_kernels_own_in_the_robots_namespace(tmp_path: Path) -> None:
    scenario = load_scenario(short_scenario(tmp_path, "default", 1.0))
    plan = host_plan(scenario, node_specs(scenario, RunMode.LOCKSTEP), run_id(tmp_path))
    faults = PacketFaults.parse(["follower1=0.2"], ["1mbit"], robot_names(scenario))
    assert faults.loss == {"follower1": 0.2} and set(faults.rate) == {
        "leader", "follower1", "follower2"}
    create(plan)
    try:
        apply_faults(plan, faults)
        for host in plan.hosts[1:]:
            rules = subprocess.run(["ip", "netns", "exec", host.namespace, "iptables", "-S"],
                                   capture_output=True, text=True, check=True).stdout
            dropping = "--probability 0.2" in rules
            assert dropping is (host.name == "follower1"), rules
            qdisc = subprocess.run(["ip", "netns", "exec", host.namespace, "tc", "qdisc",
                                    "show", "dev", host.device], capture_output=True, text=True,
                                   check=True).stdout
            assert "tbf" in qdisc and "1Mbit" in qdisc, qdisc
    finally:
        remove(plan.namespaces)


@pytest.mark.parametrize(("args", "named"), [
    (["--hosts", "per-robot", "--link-loss", "1.5"], "--link-loss"),
    (["--hosts", "per-robot", "--link-loss", "nobody=0.1"], "--link-loss"),
    (["--hosts", "per-robot", "--link-rate", "fast"], "--link-rate"),
    (["--hosts", "per-robot", "--link-outage", "follower1=5:4"], "--link-outage"),
    (["--link-loss", "0.1"], "--link-loss"),
    (["--discovery", "server"], "--discovery"),
    (["--heartbeat-period", "0.05"], "--heartbeat-period"),
    (["--hosts", "per-robot", "--heartbeat-period", "0"], "--heartbeat-period"),
    (["--history-depth", "0"], "--history-depth"),
])
def test_a_bad_network_option_exits_2_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], named: str) -> None:
    scenario = short_scenario(tmp_path, "default", 1.0)
    assert main(["run", str(scenario), "--out", str(tmp_path / "run"), *args]) == EXIT_BAD_INPUT
    assert named in capsys.readouterr().err


@pytest.mark.timeout(150)
def test_the_dry_run_plan_is_what_the_run_does(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    path = short_scenario(tmp_path, "default", 1.0)
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--hosts", "per-robot", "--discovery",
                 "server", "--dry-run"]) == 0
    plan = capsys.readouterr().out
    planned = {p.name: p.read_text() for p in sorted((out / "params").iterdir())}
    profiles = {p.name: p.read_text() for p in sorted((out / "hosts").iterdir())}
    assert not _ours(out)  # nothing made
    hosts = {line.split()[1]: line.split(": ")[1].split(", ")
             for line in plan.splitlines() if line.startswith("host ")}
    process = start_run(path, out, "--hosts", "per-robot", "--discovery", "server",
                        "--overwrite", "--no-figures")
    output = finish(process, timeout=120)
    assert process.returncode == 0, output
    assert {p.name: p.read_text() for p in sorted((out / "params").iterdir())} == planned
    assert {p.name: p.read_text() for p in sorted((out / "hosts").iterdir())} == profiles
    network = yaml.safe_load(read_bag(out / "bag").custom_data[NETWORK_KEY])
    assert {name: h["nodes"] for name, h in network["hosts"].items()} == hosts
    for name, host in network["hosts"].items():
        assert f"host {name} ({host['address']}/24)" in plan


RTPS = "udp[8:4] = 0x52545053"
"""A capture filter for RTPS: a UDP payload that starts with the protocol's magic, "RTPS"."""
SPDP_MULTICAST = "239.255.0.1"
"""The RTPS specification's multicast group for participant discovery."""
UNIQUE_FLOW_PORTS = range(7400 - 400, 7400)
"""Where Fast DDS 2.14 binds a reader that asks for a network flow of its own (the first free
port from port base - 400), whatever the domain: rmw_fastrtps's reader of the graph topic
``ros_discovery_info`` does, so the graph's updates go to these ports on every host."""


def _capture(seconds: float, interface: str, expression: str,
             namespace: str | None = None) -> subprocess.Popen[bytes]:
    """tcpdump on ``interface`` (of ``namespace``: default this machine's own) for
    ``seconds``, printing each packet's addresses; nothing resolved."""
    enter = [] if namespace is None else ["ip", "netns", "exec", namespace]
    return subprocess.Popen(["timeout", "-s", "INT", str(seconds), *enter, "tcpdump", "-nn",
                             "-q", "-l", "-i", interface, expression], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL)


def _packets(capture: subprocess.Popen[bytes]) -> list[tuple[str, str, int]]:
    """The source and destination addresses and the destination port of every packet a
    capture printed."""
    output, _ = capture.communicate(timeout=30)
    pairs = []
    for line in output.decode().splitlines():
        # "12:00:00.000000 IP 10.1.2.3.7412 > 10.1.2.1.7413: UDP, length 92"
        fields = line.split()
        if len(fields) > 4 and fields[1] == "IP" and fields[3] == ">":
            destination, port = fields[4].rstrip(":").rsplit(".", 1)
            pairs.append((fields[2].rsplit(".", 1)[0], destination, int(port)))
    return pairs


@pytest.mark.timeout(150)
def test_rtps_crosses_the_bridge_between_hosts_and_none_of_the_run_is_seen_outside(
        tmp_path: Path) -> None:
    path = short_scenario(tmp_path, "default", 8.0)
    out = tmp_path / "run"
    scenario = load_scenario(path)
    plan = host_plan(scenario, node_specs(scenario, RunMode.REALTIME), run_id(out))
    process = start_run(path, out, "--mode", "realtime", "--hosts", "per-robot",
                        "--no-figures")
    try:
        found = re.search(r"ROS_DOMAIN_ID=(\d+)", "".join(wait_for_line(process, "running", 90)))
        assert found is not None
        # The RTPS ports of the run's domain (the specification's port base 7400, gain 250).
        first = 7400 + 250 * int(found.group(1))
        on_bridge = _capture(2.0, plan.bridge, RTPS, plan.switch)
        outside = _capture(2.0, "any", f"{RTPS} and (portrange {first}-{first + 249} or net "
                                       f"{plan.subnet})")
        bridge, elsewhere = _packets(on_bridge), _packets(outside)
    finally:
        output = finish(process, timeout=120)
    assert process.returncode == 0, output
    # Every host's traffic crosses the bridge, from its own address, to the other hosts'.
    addresses = set(plan.addresses)
    assert {source for source, _, _ in bridge} == addresses, bridge[:10]
    # (and discovery's announcements to RTPS's multicast group, which stays on the bridge)
    assert {dest for _, dest, _ in bridge} <= addresses | {SPDP_MULTICAST}
    assert all(source != dest for source, dest, _ in bridge)
    # To the run's domain's ports, or to a graph reader's own port (the capture outside looks
    # for both: the domain's ports, and anything to or from the run's addresses).
    assert all(first <= port < first + 250 or port in UNIQUE_FLOW_PORTS
               for _, _, port in bridge), (
        first, [p for p in bridge if not first <= p[2] < first + 250][:10])
    # On this machine's own interfaces (loopback included) nothing of the run.
    assert elsewhere == [], elsewhere[:10]
