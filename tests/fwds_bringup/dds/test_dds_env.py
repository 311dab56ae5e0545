"""DDS stays on loopback: the confinement check, the children's environment, free domains.

The last test starts a real (short, lockstep) run in its own domain and reads every child's
environment from /proc while it runs.
"""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from fwds_bringup.dds.env import (
    check_confined,
    child_environment,
    discovery_ports,
    free_domain,
    loopback_profile,
)
from fwds_kinematics.errors import ConfigError
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import (
    environment_of,
    finish,
    processes_naming,
    start_run,
    wait_for_line,
)

BASE = {"PATH": "/usr/bin", "HOME": "/tmp", "LD_LIBRARY_PATH": "/venv/lib:/venv/ros.libs",
        "_ROS_WHEELS_BOOTSTRAP_COMPLETE": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET",
        "FASTRTPS_DEFAULT_PROFILES_FILE": "/nowhere.xml"}


def _confined() -> dict[str, str]:
    return child_environment(BASE, 42)


def test_the_childrens_environment_is_confined_and_keeps_the_bootstrap() -> None:
    env = _confined()
    check_confined(env)
    assert env["ROS_DOMAIN_ID"] == "42"
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert Path(env["FASTRTPS_DEFAULT_PROFILES_FILE"]) == loopback_profile()
    assert loopback_profile().is_file()
    # Losing LD_LIBRARY_PATH but keeping the marker would break `import rclpy` in a child.
    assert env["LD_LIBRARY_PATH"] == BASE["LD_LIBRARY_PATH"]
    assert env["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] == "1"
    assert env["HOME"] == "/tmp"


@pytest.mark.parametrize(("name", "value", "field"), [
    ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT", "ROS_AUTOMATIC_DISCOVERY_RANGE"),
    ("ROS_AUTOMATIC_DISCOVERY_RANGE", None, "ROS_AUTOMATIC_DISCOVERY_RANGE"),
    ("FASTRTPS_DEFAULT_PROFILES_FILE", "/no/such/profile.xml", "FASTRTPS_DEFAULT_PROFILES_FILE"),
    ("FASTRTPS_DEFAULT_PROFILES_FILE", None, "FASTRTPS_DEFAULT_PROFILES_FILE"),
    ("ROS_STATIC_PEERS", "192.168.1.7", "ROS_STATIC_PEERS"),
    ("ROS_DISCOVERY_SERVER", "10.0.0.1:11811", "ROS_DISCOVERY_SERVER"),
    ("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4", "FASTDDS_BUILTIN_TRANSPORTS"),
    ("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp", "RMW_IMPLEMENTATION"),
    ("ROS_DOMAIN_ID", "300", "ROS_DOMAIN_ID"),
    ("ROS_DOMAIN_ID", "", "ROS_DOMAIN_ID"),
])
def test_an_environment_that_could_leave_loopback_is_refused(
        name: str, value: str | None, field: str) -> None:
    env = _confined()
    if value is None:
        del env[name]
    else:
        env[name] = value
    with pytest.raises(ConfigError) as caught:
        check_confined(env)
    assert caught.value.field == field


def _profile(tmp_path: Path, old: str, new: str) -> str:
    text = loopback_profile().read_text()
    assert old in text
    path = tmp_path / "profile.xml"
    path.write_text(text.replace(old, new))
    return str(path)


@pytest.mark.parametrize(("old", "new"), [
    ("<useBuiltinTransports>false", "<useBuiltinTransports>true"),
    ("<interfaceWhiteList>\n          <address>127.0.0.1</address>",
     "<interfaceWhiteList>\n          <address>0.0.0.0</address>"),
    ("<initialPeersList>\n            <locator>\n              <udpv4>\n"
     "                <address>127.0.0.1</address>",
     "<initialPeersList>\n            <locator>\n              <udpv4>\n"
     "                <address>192.168.0.10</address>"),
    ("</dds>", ""),  # not well-formed
])
def test_a_profile_that_is_not_confined_to_loopback_is_refused(
        tmp_path: Path, old: str, new: str) -> None:
    env = _confined()
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = _profile(tmp_path, old, new)
    with pytest.raises(ConfigError, match="FASTRTPS_DEFAULT_PROFILES_FILE"):
        check_confined(env)


def test_the_discovery_ports_follow_the_rtps_formula() -> None:
    assert discovery_ports(0, 1) == [7400, 7410, 7411]
    assert discovery_ports(3, 2) == [8150, 8160, 8161, 8162, 8163]


def test_a_domain_whose_ports_are_taken_is_skipped() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as squatter:
        try:
            squatter.bind(("127.0.0.1", discovery_ports(97, 1)[1]))
        except OSError:
            pytest.skip("the port is in use already")
        assert free_domain(3, candidates=[97, 98]) == 98
        with pytest.raises(ConfigError, match="--domain-id"):
            free_domain(3, candidates=[97])


def test_free_domain_asks_about_every_port_of_every_participant() -> None:
    asked: list[int] = []

    def is_free(port: int) -> bool:
        asked.append(port)
        return port != discovery_ports(60, 4)[-1]

    assert free_domain(4, candidates=[60, 61], is_free=is_free) == 61
    assert asked == discovery_ports(60, 4) + discovery_ports(61, 4)


@pytest.mark.dds
@pytest.mark.timeout(120)
def test_every_child_of_a_run_has_dds_confined_to_loopback(tmp_path: Path) -> None:
    out = tmp_path / "run"
    # Without the profile variable: the run must supply it to every child.
    env = {k: v for k, v in os.environ.items() if k != "FASTRTPS_DEFAULT_PROFILES_FILE"}
    run = start_run(short_scenario(tmp_path, "default", 3.0), out, "--layout", "per-node",
                    env=env)
    try:
        wait_for_line(run, "nodes ready", timeout=60)
        pids = processes_naming(str(out / "params"))
        assert len(pids) == 6, "a car per robot, the driver, a controller per follower"
        domains = set()
        for pid in pids:
            child = environment_of(pid)
            check_confined(child)
            assert Path(child["FASTRTPS_DEFAULT_PROFILES_FILE"]) == loopback_profile()
            domains.add(child["ROS_DOMAIN_ID"])
        assert len(domains) == 1
    finally:
        output = finish(run, timeout=60)
    assert run.returncode == 0, output
