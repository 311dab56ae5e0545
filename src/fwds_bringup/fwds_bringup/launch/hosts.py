"""Robots on hosts of their own (pure): which node runs on which network host of a
``fwds run --hosts per-robot``, the hosts' names and addresses, and each host's Fast DDS
profile.

One host per robot (its car, and for a follower its controller and its link nodes: a link
is the robot's radio) and one base station (the leader's driver and the orchestrator's
recorder). On this machine each host is a network namespace with one veth to a bridge in a
namespace of its own (:mod:`fwds_bringup.dds.hosts` makes them); the names carry the run's id,
and the addresses are a private /24 that exists only inside those namespaces.
"""

from __future__ import annotations

import enum
import hashlib
import ipaddress
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeVar

from fwds_bringup.launch.graph import (
    LEADER_NODE,
    RECORDER,
    NodeSpec,
    car_node,
    command_link_node,
    controller_node,
    link_node,
    robot_names,
)
from fwds_bringup.scenario.scenario import Scenario
from fwds_kinematics.errors import ConfigError

BASE = "base"
"""The base station's host name."""
PREFIX = "fwds-"
"""Every namespace a host run makes starts so (then the run's id)."""
MAX_INITIAL_PEERS = 64
"""Participant ids probed per initial peer (one process per node: more than Fast DDS's 4)."""
SERVER_PORT = 11811
"""The discovery server's UDP port on the base station (Fast DDS's default)."""
SERVER_PREFIX = "44.53.00.5f.45.50.52.4f.53.49.4d.41"
"""The discovery server's GUID prefix: Fast DDS's for server id 0."""
SERVER_NODE = "discovery_server"
"""The discovery server's process name (on the base station)."""
HEARTBEAT_PERIOD = 0.1
"""A reliable writer's heartbeat period (s) across hosts (Fast DDS's default is 3 s): a lost
sample is repaired only after a heartbeat; at 3 s a start gate lost on a lossy link started a
host's nodes seconds late (docs/decisions.md)."""


class Discovery(enum.Enum):
    """How the participants of a host run find each other."""

    SIMPLE = "simple"
    """Unicast announcements to every host's address (initial peers)."""
    SERVER = "server"
    """Through a Fast DDS discovery server on the base station; every node its client (the
    recorder a super client, which hears of every endpoint)."""


@dataclass(frozen=True)
class Host:
    """One network host: its name (a robot's, or :data:`BASE`), its namespace, its veth
    (``device`` inside the namespace, ``port`` on the bridge), its address and its nodes."""

    name: str
    namespace: str
    device: str
    port: str
    address: str
    nodes: tuple[str, ...]


@dataclass(frozen=True)
class HostPlan:
    """The hosts of one run: ``run_id`` names everything, ``switch`` is the namespace of the
    bridge ``bridge`` that joins them, ``prefix`` the length of the subnet."""

    run_id: str
    switch: str
    bridge: str
    prefix: int
    hosts: tuple[Host, ...]

    def host_of(self, node: str) -> Host:
        """The host that runs ``node``."""
        for host in self.hosts:
            if node in host.nodes:
                return host
        msg = f"node {node!r} is on no host of run {self.run_id}"
        raise KeyError(msg)

    @property
    def addresses(self) -> tuple[str, ...]:
        """Every host's address."""
        return tuple(h.address for h in self.hosts)

    @property
    def subnet(self) -> ipaddress.IPv4Network:
        """The private network the hosts' addresses are in."""
        return ipaddress.IPv4Network(f"{self.hosts[0].address}/{self.prefix}", strict=False)

    @property
    def namespaces(self) -> tuple[str, ...]:
        """Every namespace of the run: the hosts', then the switch's."""
        return (*(h.namespace for h in self.hosts), self.switch)


Value = TypeVar("Value")

RATE = re.compile(r"^[0-9]+(\.[0-9]+)?(bit|kbit|mbit|gbit)$")
"""A bandwidth as ``tc`` takes it: ``500kbit``, ``2mbit``."""


@dataclass(frozen=True)
class PacketFaults:
    """Packet-level faults on robots' links (the kernel's, in each robot's namespace):
    ``loss`` the probability that a packet in or out is dropped, ``rate`` a bandwidth cap on
    what the robot sends, ``outage`` a window (s from the run's start) in which every packet
    in or out is dropped, each by robot name."""

    loss: Mapping[str, float] = field(default_factory=dict)
    rate: Mapping[str, str] = field(default_factory=dict)
    outage: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    @staticmethod
    def parse(losses: Sequence[str], rates: Sequence[str], robots: Sequence[str],
              outages: Sequence[str] = ()) -> PacketFaults:
        """``--link-loss``, ``--link-rate`` and ``--link-outage`` values, each ``VALUE``
        (every robot) or ``ROBOT=VALUE``; a :class:`ConfigError` naming the option for a bad
        one."""
        return PacketFaults(_per_robot("--link-loss", losses, robots, _probability),
                            _per_robot("--link-rate", rates, robots, _rate),
                            _per_robot("--link-outage", outages, robots, _window))

    def as_data(self) -> dict[str, dict[str, object]]:
        """As plain data, for the bag's metadata."""
        return {"loss": dict(self.loss), "rate": dict(self.rate),
                "outage": {robot: list(window) for robot, window in self.outage.items()}}


def _probability(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise ValueError(text)
    return value


def _window(text: str) -> tuple[float, float]:
    start, _, end = text.partition(":")
    window = (float(start), float(end))
    if not 0.0 <= window[0] < window[1]:
        raise ValueError(text)
    return window


_ALLOWED = {"--link-loss": "a probability in [0, 1]",
            "--link-rate": "a rate such as 500kbit or 2mbit",
            "--link-outage": "START:END in s from the run's start, START < END"}


def _rate(text: str) -> str:
    if not RATE.match(text):
        raise ValueError(text)
    return text


def _per_robot(option: str, values: Sequence[str], robots: Sequence[str],
               convert: Callable[[str], Value]) -> dict[str, Value]:
    found: dict[str, Value] = {}
    for value in values:
        robot, _, text = value.rpartition("=")
        try:
            converted = convert(text)
        except ValueError:
            raise ConfigError(option, option, _ALLOWED[option], value) from None
        if robot and robot not in robots:
            raise ConfigError(option, option, f"ROBOT=VALUE with a robot of the scenario "
                              f"({', '.join(robots)})", value)
        for name in [robot] if robot else robots:
            found[name] = converted
    return found


def run_id(out: Path) -> str:
    """A run's id, from its output directory: a rerun into the same directory has the same
    id, so it finds (and removes) what a killed run there left."""
    return hashlib.sha256(str(out.resolve()).encode()).hexdigest()[:6]


def host_plan(scenario: Scenario, nodes: Sequence[NodeSpec], run: str) -> HostPlan:
    """Every node of ``nodes`` on its host: a robot's car, controller and link nodes on the
    robot's host, the driver and the recorder on the base station."""
    robots = robot_names(scenario)
    placed = {car_node(r): r for r in robots}
    for follower in robots[1:]:
        placed |= dict.fromkeys((controller_node(follower), link_node(follower),
                                 command_link_node(follower)), follower)
    placed |= {LEADER_NODE: BASE, RECORDER: BASE}
    names = [spec.name for spec in nodes] + [RECORDER]
    lost = [name for name in names if name not in placed]
    if lost:
        msg = f"no host for nodes {lost}"
        raise ValueError(msg)
    subnet = ipaddress.ip_network(f"10.{200 + int(run[:2], 16) % 50}.{int(run[2:4], 16)}.0/24")
    addresses = subnet.hosts()
    hosts = tuple(Host(name, f"{PREFIX}{run}-{i}", f"fv{run}{i}", f"fp{run}{i}",
                       str(next(addresses)), tuple(n for n in names if placed[n] == name))
                  for i, name in enumerate((BASE, *robots)))
    return HostPlan(run, f"{PREFIX}{run}-switch", f"fb{run}", subnet.prefixlen, hosts)


def _locator(address: str, port: int | None = None) -> str:
    at = "" if port is None else f"<port>{port}</port>"
    return f"<locator><udpv4><address>{address}</address>{at}</udpv4></locator>"


def _discovery(plan: HostPlan, host: Host, discovery: Discovery, role: str) -> str:
    """The ``<builtin>`` discovery part of a profile."""
    own = _locator(host.address)
    if discovery is Discovery.SIMPLE:
        peers = "".join(_locator(h.address) for h in plan.hosts)
        return (f"<metatrafficUnicastLocatorList>{own}</metatrafficUnicastLocatorList>"
                f"<initialPeersList>{peers}</initialPeersList>")
    server = _locator(plan.hosts[0].address, SERVER_PORT)
    if role == "SERVER":
        return (f"<discovery_config><discoveryProtocol>SERVER</discoveryProtocol>"
                f"</discovery_config><metatrafficUnicastLocatorList>{server}"
                "</metatrafficUnicastLocatorList>")
    return (f"<discovery_config><discoveryProtocol>{role}</discoveryProtocol>"
            f"<discoveryServersList><RemoteServer prefix=\"{SERVER_PREFIX}\">"
            f"<metatrafficUnicastLocatorList>{server}</metatrafficUnicastLocatorList>"
            "</RemoteServer></discoveryServersList></discovery_config>"
            f"<metatrafficUnicastLocatorList>{own}</metatrafficUnicastLocatorList>")


def host_profile(plan: HostPlan, host: Host, discovery: Discovery = Discovery.SIMPLE,
                 role: str = "CLIENT", heartbeat: float = HEARTBEAT_PERIOD) -> str:
    """``host``'s Fast DDS profile: UDPv4 only, on its own address (no shared memory, which
    would pass between hosts through /dev/shm). Simple discovery: by unicast to every host's
    address (its own too: a host runs several participants). Server discovery: as a
    ``role`` (``CLIENT``, ``SUPER_CLIENT``, or ``SERVER`` for the server itself) of the
    server on the base station. Every reliable writer heartbeats every ``heartbeat`` (s)."""
    seconds, nanoseconds = divmod(round(heartbeat * 1e9), 1_000_000_000)
    prefix = f"<prefix>{SERVER_PREFIX}</prefix>" if role == "SERVER" else ""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- fwds run, hosts per-robot, run {plan.run_id}: host {host.name} ({host.address}). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>fwds_udpv4_host</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>{MAX_INITIAL_PEERS}</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>{host.address}</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="fwds_host" is_default_profile="true">
      <rtps>
        {prefix}
        <userTransports>
          <transport_id>fwds_udpv4_host</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          {_discovery(plan, host, discovery, role)}
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="fwds_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>{seconds}</sec><nanosec>{nanoseconds}</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""
