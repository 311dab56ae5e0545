"""The realtime protocol's floor: a run's topic graph at its rates, with stand-in nodes that do
no work, to say how many followers two cores can carry at all in this design.

``fwds run --mode realtime``'s nodes (``launch.graph.graph``), each a stand-in publishing and
subscribing what its node does, with the nodes' QoS, at the nodes' rates:

- a car publishes its odometry and joint states every car period, stamped with the wall time,
  and its status every 0.1 s; it takes its commands;
- a controller takes the posture and its car's odometry and joint states, and every controller
  period publishes a command stamped with the newest odometry's stamp (what a real controller
  answers) and its status;
- the driver answers each leader state with the leader's command and the posture, and every
  0.1 s publishes its status and the markers; it takes every ``/diagnostics`` message;
- the recorder (this process) takes every message and notes its receive time; it keeps them in
  memory (the real recorder also writes the bag).

Each publishes a real message's bytes (from a batch bag of the same scenario) with the stamp
rewritten: raw subscriptions and raw publishing, no model, no law. The stand-ins share
``--processes`` processes (robot ``i``'s car and controller in process ``i mod K``, the driver
with the leader), each spinning its nodes on one EventsExecutor, as a ``fwds run --layout``
does. What the table shows is the realtime contract's DDS and rclpy cost alone: latency as
``bench_scale`` measures it (the recorder's receive time of a command minus the state stamp it
answers), commands later than a controller period, the CPU of all processes per robot, and
messages published but not received by the recorder.

    ./fwds-env python benchmarks/realtime_floor.py --followers 10 20 35 50 --processes 1 2
        [--timers own shared] [--no-publish]

Writes the "realtime_floor" section of docs/performance.md (:mod:`performance_page`) unless
``--no-publish`` (then prints it). A child is ``realtime_floor.py --serve NODE,... --folder
DIR --car-hz F --controller-hz F``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from performance_page import publish, table
from protocol_floor import (
    PAYLOADS_BAG,
    READY,
    SCENARIO_FILE,
    START,
    Wired,
    read_payloads,
    write_payloads,
)
from rclpy import init
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from std_msgs.msg import String

from fwds_bringup.dds.env import check_confined, child_environment, free_domain
from fwds_bringup.launch.graph import (
    LEADER_NODE,
    Endpoints,
    car_node,
    controller_node,
    graph,
    robot_names,
)
from fwds_bringup.scenario.generate import new_scenario
from fwds_bringup.scenario.scenario import Scenario, parse_scenario
from fwds_kinematics.shapes import Shape
from fwds_sim.ros.qos import GATE_QOS
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    RunMode,
    cmd_drive_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.time import NS_PER_S

STATUS_PERIOD = 0.1
"""The cars', the driver's status and the markers' period (s): the nodes' default."""
STOP_TIMEOUT = 120.0
"""Seconds the stand-in processes have, together, to leave after SIGINT."""
DRAIN = 1.0
"""Seconds the recorder keeps taking after the stand-ins stopped publishing."""
_STAMP = struct.Struct("<iI")


def _stamp_ns(raw: bytes) -> int:
    sec, nanosec = _STAMP.unpack_from(raw, 4)
    return int(sec) * NS_PER_S + int(nanosec)


def _stamped(template: bytes, stamp_ns: int) -> bytes:
    data = bytearray(template)
    _STAMP.pack_into(data, 4, *divmod(stamp_ns, NS_PER_S))
    return bytes(data)


class StandIn(Wired):
    """One stand-in node on a shared executor: its node's publishers and raw subscriptions,
    what it does with each message, and what it counts it published."""

    def __init__(self, endpoints: Endpoints, everyone: Sequence[Endpoints], scenario: Scenario,
                 templates: dict[str, bytes]) -> None:
        super().__init__(endpoints.node, everyone, scenario)
        self.templates = templates
        self.on_start: Callable[[], None] = lambda: None
        self.published: Counter[str] = Counter()

    def publish(self, topic: str, stamp_ns: int) -> None:
        """``topic``'s recorded message stamped ``stamp_ns`` (the markers as recorded)."""
        template = self.templates[topic]
        self.publishers[topic].publish(template if topic == MARKERS_TOPIC
                                       else _stamped(template, stamp_ns))
        self.published[topic] += 1


class Timers:
    """Where a stand-in's periodic work goes: a timer of its own (as the nodes have), or, with
    ``shared``, one timer per period for all the stand-ins of the process."""

    def __init__(self, shared: bool) -> None:
        self.shared = shared
        self._jobs: dict[float, list[Callable[[], None]]] = {}

    def every(self, node: StandIn, period: float, job: Callable[[], None]) -> None:
        """Call ``job`` every ``period`` s, once :meth:`start` ran."""
        if not self.shared:
            node.node.create_timer(period, job)
            return
        jobs = self._jobs.setdefault(period, [])
        if not jobs:
            node.node.create_timer(period, lambda: [each() for each in jobs])
        jobs.append(job)


def _car(node: StandIn, robot: str, period: float, timers: Timers) -> None:
    def state() -> None:
        now = time.time_ns()
        node.publish(odom_topic(robot), now)
        node.publish(joint_states_topic(robot), now)

    def start() -> None:
        state()
        timers.every(node, period, state)
        timers.every(node, STATUS_PERIOD,
                     lambda: node.publish(DIAGNOSTICS_TOPIC, time.time_ns()))

    node.on_start = start


def _controller(node: StandIn, robot: str, period: float, timers: Timers) -> None:
    newest = [0]

    def on_message(topic: str, raw: bytes) -> None:
        if topic == odom_topic(robot):
            newest[0] = max(newest[0], _stamp_ns(raw))

    def tick() -> None:
        if newest[0]:
            node.publish(cmd_drive_topic(robot), newest[0])
            node.publish(DIAGNOSTICS_TOPIC, time.time_ns())

    node.on_message = on_message
    node.on_start = lambda: timers.every(node, period, tick)


def _driver(node: StandIn, leader: str) -> None:
    def on_message(topic: str, raw: bytes) -> None:
        if topic == odom_topic(leader):
            stamp_ns = _stamp_ns(raw)
            node.publish(cmd_drive_topic(leader), stamp_ns)
            node.publish(LEADER_POSTURE_TOPIC, stamp_ns)

    def markers() -> None:
        now = time.time_ns()
        node.publish(DIAGNOSTICS_TOPIC, now)
        node.publish(MARKERS_TOPIC, now)

    def start() -> None:
        node.node.create_timer(STATUS_PERIOD, markers)

    node.on_message, node.on_start = on_message, start


def _serve(names: Sequence[str], folder: Path, car_hz: float, controller_hz: float,
           timers: Timers) -> None:
    """A child hosting the stand-ins ``names``: match, report ready, serve until SIGINT, then
    print what each published (JSON) on stdout."""
    scenario = parse_scenario((folder / SCENARIO_FILE).read_text(), SCENARIO_FILE)
    everyone = graph(scenario, RunMode.REALTIME)
    templates = read_payloads(folder / PAYLOADS_BAG)
    leader = robot_names(scenario)[0]
    init(signal_handler_options=SignalHandlerOptions.NO)
    executor = EventsExecutor()
    nodes = []
    for endpoints in (e for e in everyone if e.node in names):
        node = StandIn(endpoints, everyone, scenario, templates)
        if node.name == LEADER_NODE:
            _driver(node, leader)
        elif node.name.startswith(controller_node("")):
            _controller(node, node.name.removeprefix(controller_node("")), 1.0 / controller_hz,
                        timers)
        else:
            _car(node, node.name.removeprefix(car_node("")), 1.0 / car_hz, timers)
        executor.add_node(node.node)
        nodes.append(node)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda signum, frame: stop.set())
    started = [False]

    def on_start(msg: String) -> None:
        if not started[0]:
            started[0] = True
            for node in nodes:
                node.on_start()

    gate = nodes[0].node
    gate.create_subscription(String, START, on_start, GATE_QOS)
    ready = gate.create_publisher(String, READY, GATE_QOS)
    deadline = time.monotonic() + 120.0
    while not all(node.matched() for node in nodes):
        if time.monotonic() > deadline:
            raise SystemExit(f"realtime floor: {names[0]}... not matched within 120 s")
        executor.spin_once(timeout_sec=0.05)
    for node in nodes:
        ready.publish(String(data=node.name))
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
    published: Counter[str] = sum((node.published for node in nodes), Counter())
    print(json.dumps(published), flush=True)
    executor.shutdown()
    try_shutdown()


@dataclass(frozen=True)
class Floor:
    """One run of the stand-ins."""

    followers: int
    processes: int
    p50_ms: float
    p99_ms: float
    max_ms: float
    late: int
    commands: int
    cpu_per_robot: float
    """CPU (s) of every process over the run, per robot and second of the run."""
    cores: float
    lost: int
    gate_s: float


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _groups(everyone: Sequence[Endpoints], robots: Sequence[str], processes: int
            ) -> list[list[str]]:
    """Robot ``i``'s car and controller in group ``i mod processes``, the driver with the
    leader (robot 0)."""
    groups: list[list[str]] = [[] for _ in range(min(processes, len(robots)))]
    for i, robot in enumerate(robots):
        groups[i % len(groups)] += [car_node(robot), controller_node(robot)]
    groups[0].append(LEADER_NODE)
    known = {e.node for e in everyone}
    return [[name for name in group if name in known] for group in groups]


def measure(followers: int, processes: int, seconds: float, rates: tuple[float, float],
            shared: bool) -> Floor:
    """Stand-ins of a generated grid of ``followers`` in ``processes`` processes, ``seconds``
    of realtime at ``rates`` (cars, controllers; Hz), this process the recorder; with
    ``shared``, one timer per period and process."""
    car_hz, controller_hz = rates
    scenario = parse_scenario(new_scenario(followers, Shape.GRID, 3.0), f"grid_{followers}")
    everyone = graph(scenario, RunMode.REALTIME)
    robots = robot_names(scenario)
    env = child_environment(os.environ, free_domain(participants=processes + 1))
    check_confined(env)
    os.environ.update(env)
    with tempfile.TemporaryDirectory(prefix="fwds-rt-floor-") as tmp:
        folder = Path(tmp)
        (folder / SCENARIO_FILE).write_text(scenario.text)
        write_payloads(scenario, folder / PAYLOADS_BAG)
        launched = time.monotonic()
        children = [subprocess.Popen(
            [sys.executable, __file__, "--serve", ",".join(group), "--folder", str(folder),
             "--car-hz", str(car_hz), "--controller-hz", str(controller_hz),
             *(["--shared-timers"] if shared else [])],
            env=env, stdout=subprocess.PIPE, text=True)
            for group in _groups(everyone, robots, processes)]
        try:
            return _record(scenario, everyone, children, seconds, launched,
                           (followers, processes, controller_hz))
        finally:
            for child in children:
                if child.poll() is None:
                    child.kill()
                child.wait()
            try_shutdown()


def _record(scenario: Scenario, everyone: Sequence[Endpoints],
            children: list[subprocess.Popen[str]], seconds: float, launched: float,
            run: tuple[int, int, float]) -> Floor:
    followers, processes, controller_hz = run
    init(signal_handler_options=SignalHandlerOptions.NO)
    executor = EventsExecutor()
    recorder = StandIn(everyone[-1], everyone, scenario, {})
    executor.add_node(recorder.node)
    robots = robot_names(scenario)
    commands = {cmd_drive_topic(r) for r in robots[1:]}
    received: Counter[str] = Counter()
    latencies: list[int] = []

    def on_message(topic: str, raw: bytes) -> None:
        received[topic] += 1
        if topic in commands:
            latencies.append(time.time_ns() - _stamp_ns(raw))

    recorder.on_message = on_message
    ready: set[str] = set()

    def on_ready(msg: String) -> None:
        ready.add(msg.data)

    recorder.node.create_subscription(String, READY, on_ready, GATE_QOS)
    start = recorder.node.create_publisher(String, START, GATE_QOS)
    hosted = len(everyone) - 1
    deadline = time.monotonic() + 300.0
    while not (recorder.matched() and len(ready) == hosted):
        if time.monotonic() > deadline or any(c.poll() is not None for c in children):
            raise SystemExit(f"realtime floor, {followers} followers: the gate did not open")
        executor.spin_once(timeout_sec=0.05)
    gate_s = time.monotonic() - launched
    start.publish(String(data="start"))
    cpu_before = sum(map(_cpu_s, (c.pid for c in children))) + time.process_time()
    begin = time.monotonic()
    while time.monotonic() - begin < seconds:
        executor.spin_once(timeout_sec=0.05)
    wall = time.monotonic() - begin
    cpu = sum(map(_cpu_s, (c.pid for c in children))) + time.process_time() - cpu_before
    for child in children:
        child.send_signal(signal.SIGINT)
    end = time.monotonic() + DRAIN
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    published: Counter[str] = Counter()
    for child in children:
        out, _ = child.communicate(timeout=STOP_TIMEOUT)
        published.update(json.loads(out.strip().splitlines()[-1]))
    executor.shutdown()
    ms = np.asarray(latencies, dtype=float) / 1e6
    return Floor(followers, processes, float(np.median(ms)), float(np.percentile(ms, 99)),
                 float(ms.max()), int(np.sum(ms > 1000.0 / controller_hz)), len(ms),
                 cpu / wall / len(robots), cpu / wall,
                 sum(max(0, n - received[t]) for t, n in published.items()), gate_s)


HEADER = ["followers", "processes", "timers", "latency p50 / p99 / max (ms)",
          "late / commands", "CPU per robot (%)", "cores", "lost", "to the gate (s)"]


def cells(f: Floor, timers: str) -> list[str]:
    """One run's row of the table."""
    return [str(f.followers), str(f.processes), timers,
            f"{f.p50_ms:.1f} / {f.p99_ms:.1f} / {f.max_ms:.1f}", f"{f.late:,} / {f.commands:,}",
            f"{100 * f.cpu_per_robot:.1f}", f"{f.cores:.2f}", f"{f.lost:,}", f"{f.gate_s:.1f}"]


def carried(results: Sequence[tuple[Floor, str]]) -> list[str]:
    """Per process count and timer scheme, the most followers carried (nothing late, nothing
    lost), and the fewest not."""
    lines = []
    for processes, timers in dict.fromkeys((f.processes, t) for f, t in results):
        runs = [f for f, t in results if f.processes == processes and t == timers]
        good = [f.followers for f in runs if f.late == 0 and f.lost == 0]
        bad = [f.followers for f in runs if f.late or f.lost]
        lines.append(f"{max(good) if good else 'none'} in {processes} "
                     f"process{'es' if processes > 1 else ''} with {timers} timers"
                     + (f" (not {min(bad)})" if bad else ""))
    return lines


def body(results: Sequence[tuple[Floor, str]], seconds: float, rates: tuple[float, float]
         ) -> str:
    """The section of docs/performance.md: the table as printed and what it shows."""
    car_hz, controller_hz = rates
    return "\n\n".join([
        "The realtime topic graph of a generated grid at the contract's rates (cars "
        f"{car_hz:g} Hz, controllers {controller_hz:g} Hz, statuses and markers "
        f"{1 / STATUS_PERIOD:g} Hz) with stand-in nodes that do no work: each publishes a "
        "real message's bytes with the stamp rewritten and takes its inputs raw, a controller "
        "answers its car's newest odometry stamp, and the recorder (the benchmark's own "
        "process) takes every message and keeps it in memory, writing no bag. No run of this "
        f"design's nodes can carry more. {seconds:g} s a run; `processes` the stand-ins' "
        "processes besides the recorder's (robot i's car and controller in process i mod K); "
        "`timers` a timer per node as the nodes have (own), or one per process and period "
        "calling them all (shared); latency the recorder's receive time of a command minus "
        f"the state stamp it answers; late: later than a controller period "
        f"({1000 / controller_hz:g} ms); lost: published but not received by the recorder.",
        table(HEADER, [cells(f, timers) for f, timers in results]),
        "The most followers carried (no command late, nothing lost) of the counts measured: "
        + "; ".join(carried(results)) + ".",
    ])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--followers", type=int, nargs="+", default=[10, 20, 35, 50])
    parser.add_argument("--processes", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--car-hz", type=float, default=100.0)
    parser.add_argument("--controller-hz", type=float, default=50.0)
    parser.add_argument("--timers", nargs="+", choices=["own", "shared"], default=["own"],
                        help="a timer per stand-in (as the nodes), or one per process and "
                             "period")
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section, do not write docs/performance.md")
    parser.add_argument("--shared-timers", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--serve", help=argparse.SUPPRESS)
    parser.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.serve:
        _serve(args.serve.split(","), args.folder, args.car_hz, args.controller_hz,
               Timers(args.shared_timers))
        return
    print(f"realtime floor: stand-ins, {args.seconds:g} s, cars {args.car_hz:g} Hz, "
          f"controllers {args.controller_hz:g} Hz (deadline {1000 / args.controller_hz:g} ms)")
    print("| " + " | ".join(HEADER) + " |")
    print("|" + "---|" * len(HEADER))
    results: list[tuple[Floor, str]] = []
    for followers in args.followers:
        for processes in args.processes:
            for timers in args.timers:
                f = measure(followers, processes, args.seconds,
                            (args.car_hz, args.controller_hz), timers == "shared")
                results.append((f, timers))
                print("| " + " | ".join(cells(f, timers)) + " |", flush=True)
    text = body(results, args.seconds, (args.car_hz, args.controller_hz))
    if args.no_publish:
        print(f"\n{text}")
    else:
        publish("realtime_floor", text)


if __name__ == "__main__":
    main()
