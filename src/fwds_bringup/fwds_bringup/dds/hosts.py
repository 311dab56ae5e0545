"""The hosts of a ``fwds run --hosts per-robot`` on this machine: network namespaces joined by
a bridge (the imperative side of :mod:`fwds_bringup.launch.hosts`).

Every device is made inside the run's namespaces (``ip link add ... netns``): nothing is added
to the machine's own network, the hosts have one address each in a private /24 and no route
beyond it, and the bridge's namespace has no address at all. :func:`made` removes them all on
every way out; :func:`remove_leftovers` removes what a killed run of the same id left.
Needs root (``ip netns``); :func:`require_root` says so first.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import subprocess
from collections.abc import Iterator, Sequence
from pathlib import Path

from fwds_bringup.dds.errors import RunFailedError
from fwds_bringup.launch.hosts import PREFIX, Host, HostPlan, PacketFaults
from fwds_kinematics.errors import ConfigError

_CLONE_NEWNET = 0x40000000  # linux/sched.h
_LIBC = ctypes.CDLL(None, use_errno=True)
NETNS_DIR = Path("/run/netns")


def require_root(euid: int | None = None) -> None:
    """Refuse (:class:`ConfigError`, exit 2) a host run without root: ``ip netns`` needs it."""
    if (os.geteuid() if euid is None else euid) != 0:
        raise ConfigError("--hosts", "--hosts", "root (network namespaces need it), or no "
                          "--hosts (one host, on loopback)", f"user id {euid or os.geteuid()}")


def _ip(*args: str, namespace: str | None = None) -> None:
    command = ["ip", *(("-n", namespace) if namespace else ()), *args]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RunFailedError(f"{' '.join(command)}: {done.stderr.strip()}")


def namespaces() -> list[str]:
    """The network namespaces of this machine (``ip netns list``), by name."""
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True,
                            check=True).stdout
    return [line.split()[0] for line in listed.splitlines() if line.strip()]


def remove(names: Sequence[str]) -> None:
    """Delete the namespaces ``names`` that exist (their devices go with them)."""
    present = set(namespaces())
    for name in names:
        if name in present:
            subprocess.run(["ip", "netns", "delete", name], capture_output=True, check=False)


def remove_leftovers(run_id: str) -> list[str]:
    """Delete the namespaces a run of id ``run_id`` left (killed before it could); which."""
    left = [name for name in namespaces() if name.startswith(f"{PREFIX}{run_id}-")]
    remove(left)
    return left


def create(plan: HostPlan) -> None:
    """Make the run's namespaces, the bridge and one veth per host, addressed and up."""
    for name in plan.namespaces:
        _ip("netns", "add", name)
    _ip("link", "set", "lo", "up", namespace=plan.switch)
    _ip("link", "add", plan.bridge, "type", "bridge", namespace=plan.switch)
    _ip("link", "set", plan.bridge, "up", namespace=plan.switch)
    for host in plan.hosts:
        _connect(plan, host)


def _connect(plan: HostPlan, host: Host) -> None:
    _ip("link", "add", host.device, "netns", host.namespace, "type", "veth", "peer", "name",
        host.port, "netns", plan.switch)
    _ip("link", "set", host.port, "master", plan.bridge, "up", namespace=plan.switch)
    _ip("link", "set", "lo", "up", namespace=host.namespace)
    _ip("addr", "add", f"{host.address}/{plan.prefix}", "dev", host.device,
        namespace=host.namespace)
    _ip("link", "set", host.device, "up", namespace=host.namespace)


def _run_in(namespace: str, *command: str) -> None:
    done = subprocess.run(["ip", "netns", "exec", namespace, *command], capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        raise RunFailedError(f"{' '.join(command)} in {namespace}: {done.stderr.strip()}")


def apply_faults(plan: HostPlan, faults: PacketFaults) -> None:
    """Each robot's packet faults, in its namespace: random loss of packets in and out on its
    veth (iptables' statistic match), and a token-bucket cap on what it sends (tc tbf)."""
    for host in plan.hosts:
        loss = faults.loss.get(host.name, 0.0)
        if loss > 0.0:
            for chain, way in (("INPUT", "-i"), ("OUTPUT", "-o")):
                _run_in(host.namespace, "iptables", "-A", chain, way, host.device, "-m",
                        "statistic", "--mode", "random", "--probability", f"{loss:.6f}",
                        "-j", "DROP")
        rate = faults.rate.get(host.name)
        if rate is not None:
            _run_in(host.namespace, "tc", "qdisc", "add", "dev", host.device, "root", "tbf",
                    "rate", rate, "burst", "32kbit", "latency", "400ms")


class Outages:
    """The robots' link outages of a run, each a shell in the robot's namespace that drops
    every packet on its veth from ``start`` to ``end`` s after :meth:`start`, stopped by
    :meth:`stop` (or with the namespaces)."""

    def __init__(self, plan: HostPlan, faults: PacketFaults) -> None:
        self._plan, self._faults = plan, faults
        self._running: list[subprocess.Popen[bytes]] = []

    def start(self) -> None:
        """The run has started: count from now."""
        for host in self._plan.hosts:
            window = self._faults.outage.get(host.name)
            if window is None:
                continue
            rules = [f"{chain} {way} {host.device} -j DROP"
                     for chain, way in (("INPUT", "-i"), ("OUTPUT", "-o"))]
            script = (f"sleep {window[0]}; " + "; ".join(f"iptables -I {r}" for r in rules)
                      + f"; sleep {window[1] - window[0]}; "
                      + "; ".join(f"iptables -D {r}" for r in rules))
            self._running.append(subprocess.Popen(
                ["ip", "netns", "exec", host.namespace, "sh", "-c", script],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))

    def stop(self) -> None:
        """End the outages that are still to come or under way."""
        for process in self._running:
            if process.poll() is None:
                process.kill()
            process.wait()


@contextlib.contextmanager
def made(plan: HostPlan, faults: PacketFaults | None = None) -> Iterator[HostPlan]:
    """The run's hosts, made (after removing a killed run's leftovers) with their packet
    ``faults``, and removed again on every way out."""
    remove_leftovers(plan.run_id)
    try:
        create(plan)
        if faults is not None:
            apply_faults(plan, faults)
        yield plan
    finally:
        remove(plan.namespaces)


def in_namespace(namespace: str, argv: Sequence[str]) -> tuple[str, ...]:
    """``argv`` run inside ``namespace`` (``ip netns exec`` execs it: the pid is the node's)."""
    return ("ip", "netns", "exec", namespace, *argv)


@contextlib.contextmanager
def entered(namespace: str) -> Iterator[None]:
    """The calling thread inside ``namespace``, and back in its own on the way out (threads
    it starts meanwhile, rclpy's among them, stay where they were started)."""
    with open("/proc/self/ns/net", "rb") as own, open(NETNS_DIR / namespace, "rb") as target:
        if _LIBC.setns(target.fileno(), _CLONE_NEWNET) != 0:
            raise OSError(ctypes.get_errno(), f"setns into {namespace}")
        try:
            yield
        finally:
            if _LIBC.setns(own.fileno(), _CLONE_NEWNET) != 0:
                raise OSError(ctypes.get_errno(), "setns back")
