"""The lockstep protocol's floor: a run's topic graph over DDS with stand-in nodes that do no work.

One process per node, as ``fwds run`` starts them. Each stand-in publishes and subscribes what
its node does (``launch.graph.graph``, the graph the start gate is counted from), with the nodes'
QoS, and answers in the protocol's order (docs/dds_stack.md, "Lockstep"):

- a car answers the command of its step with its next state (``odom``, ``joint_states``), and
  its status every 10th step;
- the driver answers once it has the leader's state and ``/clock`` of the step: the leader's
  command and posture, and on every 10th step its status and the markers;
- a controller answers the posture and its car's state with a command and its controller
  state, and its status every 10th step;
- the recorder (this process) takes every message and publishes ``/clock`` once it has every
  car's state of the step.

A stand-in reads only the step from a stamp and publishes a real message's bytes (from a batch
bag of the same scenario) with the stamp rewritten: raw subscriptions and raw publishing, no
model, no law, no bag. What it costs is the protocol's DDS and rclpy traffic alone, so no run
of these nodes can step faster on this machine.

Run by :mod:`bench_dds`; a child is ``protocol_floor.py --node NAME --folder DIR`` (the
scenario and the payload bag its parent wrote there).
"""

from __future__ import annotations

import argparse
import os
import signal
import struct
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import yaml
from rclpy import init
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from rosbags.rosbag2 import Reader
from std_msgs.msg import String

from fwds_bringup.bag.batch_writer import write_sim_bag
from fwds_bringup.dds.env import check_confined, child_environment, free_domain
from fwds_bringup.dds.lockstep import Lockstep
from fwds_bringup.dds.session import message_class
from fwds_bringup.launch.graph import (
    LEADER_NODE,
    RECORDER,
    Endpoints,
    car_node,
    controller_node,
    graph,
    robot_names,
    topics,
)
from fwds_bringup.scenario.scenario import Scenario, parse_scenario
from fwds_kinematics.batch import simulate
from fwds_sim.ros.qos import CLOCK_QOS, DATA_QOS, GATE_QOS
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    RunMode,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.qos import QosKind
from fwds_sim.wire.time import NS_PER_S

READY, START = "/protocol_floor/ready", "/protocol_floor/start"
SCENARIO_FILE, PAYLOADS_BAG = "scenario.yaml", "payloads"
STOP_TIMEOUT = 120.0
"""Seconds the stand-ins have, together, to leave after SIGINT before they are killed."""
EVERY = 10
"""Statuses and markers every 10th step: the default 0.1 s at dt = 0.01 s."""


def _step_of(raw: bytes) -> int:
    return int(struct.unpack_from("<i", raw, 4)[0])  # a header's stamp seconds (or Clock's)


def _stamped(template: bytes, step: int) -> bytes:
    data = bytearray(template)
    struct.pack_into("<i", data, 4, step)
    return bytes(data)


def write_payloads(scenario: Scenario, bag: Path) -> None:
    """A 0.2 s batch bag of ``scenario`` at ``bag``: the messages the stand-ins publish."""
    document = yaml.safe_load(scenario.text)
    document["timing"]["duration"] = 0.2
    short = parse_scenario(yaml.safe_dump(document), "protocol floor payloads")
    result = simulate(short.formation, short.initial, short.timing)
    write_sim_bag(result, short.formation, short.name, short.text, bag)


def read_payloads(bag: Path) -> dict[str, bytes]:
    """One message per topic from :func:`write_payloads`' bag: each topic's first, and of
    ``/diagnostics`` (statuses of several kinds) the largest."""
    found: dict[str, bytes] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            topic = connection.topic
            if topic == DIAGNOSTICS_TOPIC:
                found[topic] = max(found.get(topic, b""), raw, key=len)
            else:
                found.setdefault(topic, raw)
    return found


class Wired:
    """A stand-in's node: the publishers and raw subscriptions of the node ``name`` of
    ``everyone`` (``launch.graph.graph``), with the nodes' QoS, each message handed to
    ``on_message(topic, raw)``. Made once the context is initialised."""

    def __init__(self, name: str, everyone: Sequence[Endpoints], scenario: Scenario) -> None:
        endpoints = next(e for e in everyone if e.node == name)
        self.name = name
        self.node = Node(f"floor_{self.name}")
        self.on_message: Callable[[str, bytes], None] = lambda topic, raw: None
        kinds = {t.name: t for t in topics(scenario)}
        self.publishers: dict[str, Any] = {}
        self._waits: list[tuple[Callable[[], int], int]] = []
        for topic in endpoints.publishes:
            pub = self.node.create_publisher(message_class(kinds[topic].msgtype), topic,
                                             _qos(kinds[topic].qos))
            self.publishers[topic] = pub
            readers = sum(topic in e.subscribes for e in everyone)
            self._waits.append((pub.get_subscription_count, readers))
        for topic in endpoints.subscribes:
            sub = self.node.create_subscription(
                message_class(kinds[topic].msgtype), topic, self._handler(topic),
                _qos(kinds[topic].qos), raw=True)
            writers = sum(topic in e.publishes for e in everyone)
            self._waits.append((sub.get_publisher_count, writers))

    def _handler(self, topic: str) -> Callable[[bytes], None]:
        return lambda raw: self.on_message(topic, raw)

    def matched(self) -> bool:
        """Every publisher and subscription has matched all of its counterparts."""
        return all(count() >= wanted for count, wanted in self._waits)


class StandIn(Wired):
    """One stand-in node in a process of its own: its node's publishers and raw subscriptions,
    the gate, and what to do with each message (``on_message(topic, raw)``) and at the start
    (``on_start()``)."""

    def __init__(self, name: str, everyone: Sequence[Endpoints], scenario: Scenario,
                 templates: dict[str, bytes]) -> None:
        # Not rclpy's SIGINT handler: it shuts the context down under a publishing callback.
        init(signal_handler_options=SignalHandlerOptions.NO)
        super().__init__(name, everyone, scenario)
        self.executor = EventsExecutor()
        self.executor.add_node(self.node)
        self.templates = templates
        self.on_start: Callable[[], None] = lambda: None
        self.started = False
        self.ready_pub = self.node.create_publisher(String, READY, GATE_QOS)
        self._start_sub = self.node.create_subscription(String, START, self._start, GATE_QOS)

    def publish(self, topic: str, step: int) -> None:
        """``topic``'s recorded message, stamped ``step`` (the markers as recorded: a
        MarkerArray starts with its count, not a header)."""
        template = self.templates[topic]
        self.publishers[topic].publish(template if topic == MARKERS_TOPIC
                                       else _stamped(template, step))

    def _start(self, msg: String) -> None:
        if not self.started:
            self.started = True
            self.on_start()

    def spin_until(self, done: Callable[[], bool], timeout: float) -> None:
        """Spin until ``done()``; fail after ``timeout`` s."""
        spin_until(self.executor.spin_once, done, timeout, f"protocol floor: {self.name}")


def spin_until(spin_once: Callable[..., None], done: Callable[[], bool], timeout: float,
               what: str) -> None:
    """Call an executor's ``spin_once`` until ``done()``; exit naming ``what`` after
    ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            msg = f"{what} not done within {timeout:g} s"
            raise SystemExit(msg)
        spin_once(timeout_sec=0.05)


def _qos(kind: QosKind) -> Any:
    return CLOCK_QOS if kind is QosKind.CLOCK else DATA_QOS


def _car(node: StandIn, robot: str, steps: int) -> None:
    at = [0]

    def publish_state() -> None:
        node.publish(odom_topic(robot), at[0])
        node.publish(joint_states_topic(robot), at[0])
        if at[0] % EVERY == 0:
            node.publish(DIAGNOSTICS_TOPIC, at[0])

    def on_message(topic: str, raw: bytes) -> None:
        if _step_of(raw) == at[0] and at[0] < steps:
            at[0] += 1
            publish_state()

    node.on_message, node.on_start = on_message, publish_state


def _controller(node: StandIn, robot: str, inputs: int) -> None:
    arrived: Counter[int] = Counter()

    def on_message(topic: str, raw: bytes) -> None:
        step = _step_of(raw)
        arrived[step] += 1
        if arrived[step] == inputs:
            del arrived[step]
            node.publish(cmd_drive_topic(robot), step)
            node.publish(controller_state_topic(robot), step)
            if step % EVERY == 0:
                node.publish(DIAGNOSTICS_TOPIC, step)

    node.on_message = on_message


def _driver(node: StandIn, leader: str, states: int) -> None:
    watched = {CLOCK_TOPIC, odom_topic(leader), joint_states_topic(leader)}
    arrived: Counter[int] = Counter()
    clock, step = [-1], [0]

    def answer() -> None:
        k = step[0]
        if arrived[k] < states or clock[0] < k:
            return
        del arrived[k]
        node.publish(cmd_drive_topic(leader), k)
        node.publish(LEADER_POSTURE_TOPIC, k)
        if k % EVERY == 0:
            node.publish(DIAGNOSTICS_TOPIC, k)
            node.publish(MARKERS_TOPIC, k)
        step[0] += 1

    def on_message(topic: str, raw: bytes) -> None:
        if topic not in watched:
            return  # the followers' states: for the markers, which the stand-in does not draw
        if topic == CLOCK_TOPIC:
            clock[0] = _step_of(raw)
        else:
            arrived[_step_of(raw)] += 1
        if node.started:
            answer()

    node.on_message, node.on_start = on_message, answer


def _serve(name: str, folder: Path) -> None:
    """A stand-in child: match, report ready, serve until SIGINT."""
    scenario = parse_scenario((folder / SCENARIO_FILE).read_text(), SCENARIO_FILE)
    everyone = graph(scenario, RunMode.LOCKSTEP)
    node = StandIn(name, everyone, scenario, read_payloads(folder / PAYLOADS_BAG))
    mine = next(e for e in everyone if e.node == name)
    robots = robot_names(scenario)
    if name == LEADER_NODE:
        _driver(node, robots[0], 2)  # the leader's odometry and joint states
    elif name in {controller_node(r) for r in robots}:
        _controller(node, name.removeprefix(controller_node("")), len(mine.subscribes))
    else:
        _car(node, name.removeprefix(car_node("")), scenario.timing.steps)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda signum, frame: stop.set())
    node.spin_until(node.matched, timeout=60.0)
    node.ready_pub.publish(String(data=name))
    while not stop.is_set():
        node.executor.spin_once(timeout_sec=0.05)
    try_shutdown()


def floor_rate(scenario: Scenario, folder: Path) -> float:
    """Lockstep steps/s of stand-ins for ``scenario``'s nodes, this process being the recorder;
    ``folder`` (empty) holds what the children read."""
    env = child_environment(os.environ, free_domain(participants=len(graph(
        scenario, RunMode.LOCKSTEP))))
    check_confined(env)
    os.environ.update(env)
    (folder / SCENARIO_FILE).write_text(scenario.text)
    write_payloads(scenario, folder / PAYLOADS_BAG)
    endpoints = graph(scenario, RunMode.LOCKSTEP)
    children = [subprocess.Popen(
        [sys.executable, __file__, "--node", e.node, "--folder", str(folder)], env=env)
        for e in endpoints if e.node != RECORDER]
    try:
        node = StandIn(RECORDER, endpoints, scenario, read_payloads(folder / PAYLOADS_BAG))
        return _record(node, scenario, len(children))
    finally:
        for child in children:
            child.send_signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_TIMEOUT
        for child in children:
            try:
                child.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:  # dozens of stand-ins leave slowly on 2 cores
                child.kill()
                child.wait()
        try_shutdown()


def _record(node: StandIn, scenario: Scenario, children: int) -> float:
    robots = robot_names(scenario)
    steps = scenario.timing.steps
    ready: set[str] = set()

    def on_ready(msg: String) -> None:
        ready.add(msg.data)

    node.node.create_subscription(String, READY, on_ready, GATE_QOS)
    kept: list[bytes] = []
    # The recorder's own clock authority, on the stand-ins' stamps: step k is stamped k s.
    lockstep = Lockstep(robots, 1.0, steps)
    odometry = {odom_topic(r): r for r in robots}
    commands = {cmd_drive_topic(r): r for r in robots}

    def on_message(topic: str, raw: bytes) -> None:
        kept.append(raw)
        if topic in odometry:
            for step in lockstep.odometry(odometry[topic], _step_of(raw) * NS_PER_S):
                node.publish(CLOCK_TOPIC, step)
        elif topic in commands:
            lockstep.command(commands[topic], _step_of(raw) * NS_PER_S)

    node.on_message = on_message
    start_pub = node.node.create_publisher(String, START, GATE_QOS)
    node.spin_until(lambda: (node.matched() and len(ready) == children
                             and start_pub.get_subscription_count() >= children), 120.0)
    begin = time.perf_counter()
    start_pub.publish(String(data="start"))
    node.spin_until(lambda: lockstep.finished, timeout=600.0)
    return steps / (time.perf_counter() - begin)


def main() -> None:
    """One stand-in child (the benchmark starts them)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--node", required=True)
    parser.add_argument("--folder", type=Path, required=True)
    args = parser.parse_args()
    _serve(args.node, args.folder)


if __name__ == "__main__":
    main()
