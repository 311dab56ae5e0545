"""What the tests over DDS share: a ROS domain per test, node processes, an in-test node.

Every test that starts DDS gets its own ``ROS_DOMAIN_ID`` (:func:`next_domain`), checked
free on 127.0.0.1 and confined to loopback (:func:`fwds_bringup.dds.env.check_confined`) before
any participant exists. Node processes (:class:`NodeProcess`) get the test's environment with
that domain; the test drives them from a :class:`Probe` in its own rclpy context.

Tests import it as ``tests.support.ros_support`` (see tests/conftest.py).
"""

from __future__ import annotations

import itertools
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rclpy.context import Context
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Header, String

from fwds_bringup.dds.env import check_confined, child_environment, free_domain
from fwds_bringup.dds.shm import remove_leftovers
from fwds_bringup.launch.params import ros_params_yaml
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.qos import DATA_QOS, GATE_QOS
from fwds_sim.wire.contract import READY_TOPIC, START_TOPIC
from fwds_sim.wire.controller_state import ControllerState, state_of, state_row
from tests.support.dds_guard import refuse_unmarked

DOMAIN_IDS = range(50, 100)
"""Domains for these tests; a run of ``fwds`` picks its own among 20..100 if free."""
PARTICIPANTS = 8
"""Participants a test may start in its domain (for the free-port check)."""
STOP_TIMEOUT = 5.0
"""Seconds a node process has to exit after SIGINT before it is killed."""

# One sequence per test session, starting at a place that depends on the process, so that
# two sessions at once (or pytest-xdist workers) mostly stay out of each other's way.
_CANDIDATES = itertools.cycle(
    [DOMAIN_IDS[(os.getpid() + i) % len(DOMAIN_IDS)] for i in range(len(DOMAIN_IDS))])


def next_domain() -> int:
    """The next domain id of the sequence whose DDS ports on 127.0.0.1 are free."""
    refuse_unmarked()
    return free_domain(PARTICIPANTS, (next(_CANDIDATES) for _ in DOMAIN_IDS))


@dataclass(frozen=True)
class RosDomain:
    """A test's domain: its id, the test's rclpy context in it, the children's environment
    (the test's own, confined to loopback, with that domain), and the node processes started
    in it (:meth:`close` stops them)."""

    domain_id: int
    context: Context
    env: dict[str, str]
    processes: list[NodeProcess] = field(default_factory=list)
    opened: float = field(default_factory=time.time)
    """When it was opened (s, epoch)."""

    def close(self) -> None:
        """Stop every node process still running, shut the context down, and remove the
        shared-memory files of Fast DDS that a process killed left (as a run does)."""
        for process in self.processes:
            process.stop()
        self.context.try_shutdown()
        remove_leftovers(domain_id=self.domain_id, since=self.opened)


def open_domain() -> RosDomain:
    """A fresh domain with an initialised context; refuses to start DDS unconfined."""
    domain_id = next_domain()
    env = child_environment(os.environ, domain_id)
    check_confined(env)
    # The test process itself joins the domain with its own environment: confined too.
    check_confined({**os.environ, "ROS_DOMAIN_ID": str(domain_id)})
    context = Context()
    context.init(domain_id=domain_id)
    return RosDomain(domain_id, context, env)


class NodeProcess:
    """``python -m <module> --ros-args --params-file ... -r __node:=<name>`` in the test's
    domain, its stdout and stderr kept in files under ``folder``."""

    def __init__(self, module: str, name: str, parameters: Mapping[str, object],
                 domain: RosDomain, folder: Path) -> None:
        refuse_unmarked()
        folder.mkdir(parents=True, exist_ok=True)
        params = folder / f"{name}.yaml"
        params.write_text(ros_params_yaml("/**", parameters))
        self.name = name
        self._out, self._err = folder / f"{name}.out", folder / f"{name}.err"
        with self._out.open("wb") as out, self._err.open("wb") as err:
            self.process = subprocess.Popen(
                [sys.executable, "-m", module, "--ros-args", "--params-file", str(params),
                 "-r", f"__node:={name}"], env=domain.env, stdout=out, stderr=err)
        domain.processes.append(self)

    def wait(self, timeout: float) -> int:
        """The exit code, once the process has ended by itself; if it has not within
        ``timeout`` (s), an AssertionError with its output and where each of its threads
        waits (:func:`stacks`)."""
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            where = stacks(self.process.pid)
            message = (f"{self.name} did not end within {timeout:g} s; its output: "
                       f"{self.output()!r}; its threads:\n{where}")
            raise AssertionError(message) from None

    def stop(self) -> int:
        """SIGINT, as Ctrl-C would; killed if it does not end in time. The exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode

    def output(self) -> str:
        """What it wrote to stdout and stderr (ROS logs go to stderr)."""
        return self._out.read_text() + self._err.read_text()


def stacks(pid: int) -> str:
    """Every thread's native stack of process ``pid`` (gdb's backtraces), to tell where a hung
    process waits; what stopped it if gdb is not there or fails."""
    gdb = shutil.which("gdb")
    if gdb is None:
        return "(no gdb on this machine to show them)"
    try:
        done = subprocess.run([gdb, "-p", str(pid), "-batch", "-ex", "thread apply all bt"],
                              capture_output=True, text=True, timeout=60, check=False)
    except subprocess.TimeoutExpired:
        return "(gdb did not answer within 60 s)"
    return done.stdout + done.stderr


class Probe:
    """The test's own node: collects messages, publishes, and runs the start gate."""

    def __init__(self, domain: RosDomain, name: str = "probe") -> None:
        self.node = Node(name, context=domain.context)
        self._executor = EventsExecutor(context=domain.context)
        self._executor.add_node(self.node)
        self.ready: list[str] = self.collect(String, READY_TOPIC, GATE_QOS)
        self._start = self.node.create_publisher(Header, START_TOPIC, GATE_QOS)

    def add(self, node: Node) -> None:
        """Spin ``node`` (of the same context) with the probe."""
        self._executor.add_node(node)

    def collect(self, msg_type: Any, topic: str, qos: QoSProfile = DATA_QOS) -> list[Any]:
        """A list that fills with every message received on ``topic`` (String: its data)."""
        received: list[Any] = []
        strings = msg_type is String

        def take(msg: Any) -> None:
            received.append(msg.data if strings else msg)

        self.node.create_subscription(msg_type, topic, take, qos)
        return received

    def publisher(self, msg_type: Any, topic: str, qos: QoSProfile = DATA_QOS) -> Any:
        """A publisher on ``topic``."""
        return self.node.create_publisher(msg_type, topic, qos)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``done()`` or ``timeout`` (s) has passed; whether it got done."""
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() > end:
                return False
            self._executor.spin_once(timeout_sec=0.02)
        return True

    def spin_for(self, seconds: float) -> None:
        """Spin for ``seconds`` whatever arrives."""
        self.spin_until(lambda: False, seconds)

    def wait_for_subscribers(self, publisher: Any, count: int, timeout: float = 10.0) -> None:
        """Until ``publisher`` has matched ``count`` subscriptions (or fail)."""
        assert self.spin_until(lambda: publisher.get_subscription_count() >= count, timeout), (
            f"{publisher.topic_name}: {publisher.get_subscription_count()} of {count} "
            "subscriptions matched")

    def start(self, *names: str, stamp_ns: int = 0, timeout: float = 15.0) -> None:
        """Wait for every node of ``names`` on /fwds/ready, then publish /fwds/start."""
        assert self.spin_until(lambda: set(names) <= set(self.ready), timeout), (
            f"ready: {self.ready}, expected {names}")
        self._start.publish(Header(stamp=msgs.to_time(stamp_ns)))

    def close(self) -> None:
        """Destroy the node (its context is the fixture's to shut down)."""
        self._executor.shutdown()
        self.node.destroy_node()  # type: ignore[no-untyped-call]


def at_least(items: list[Any], count: int) -> Callable[[], bool]:
    """A condition for :meth:`Probe.spin_until`: ``items`` has ``count`` entries or more."""
    return lambda: len(items) >= count


def statuses(arrays: list[Any], name: str) -> Iterator[Any]:
    """Every DiagnosticStatus called ``name`` in the collected DiagnosticArrays."""
    return (s for array in arrays for s in array.status if s.name == name)


def controller_state(message: Any) -> ControllerState:
    """A received ``controller_state`` message (rclpy's), read by joint name."""
    return state_of(msgs.from_time(message.header.stamp),
                    state_row(message.name, message.position))


def values(status: Any) -> dict[str, str]:
    """A DiagnosticStatus's key-value pairs."""
    return {kv.key: kv.value for kv in status.values}
