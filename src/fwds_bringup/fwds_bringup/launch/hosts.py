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

import hashlib
import ipaddress
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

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

BASE = "base"
"""The base station's host name."""
PREFIX = "fwds-"
"""Every namespace a host run makes starts so (then the run's id)."""
MAX_INITIAL_PEERS = 64
"""Participant ids probed per initial peer (one process per node: more than Fast DDS's 4)."""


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
    def namespaces(self) -> tuple[str, ...]:
        """Every namespace of the run: the hosts', then the switch's."""
        return (*(h.namespace for h in self.hosts), self.switch)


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


def host_profile(plan: HostPlan, host: Host) -> str:
    """``host``'s Fast DDS profile: UDPv4 only, on its own address (no shared memory, which
    would pass between hosts through /dev/shm), discovery by unicast to every host's address
    (its own too: a host runs several participants)."""
    peers = "\n".join(f"            <locator><udpv4><address>{h.address}</address></udpv4>"
                      "</locator>" for h in plan.hosts)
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
        <userTransports>
          <transport_id>fwds_udpv4_host</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>{host.address}</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
{peers}
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""
