"""Throughput and latency of ``fwds run`` over DDS, beside the raw rclpy round trip.

Prints, all measured in this one invocation, each DDS run in a domain of its own on loopback:

- lockstep steps/s (wall time from the start gate to the end; start-up not counted) for the
  default scenario's leader and 2 followers, and for a leader and 5 followers;
- the round-trip rate of a raw rclpy ping-pong between two processes (EventsExecutor, raw
  subscriptions, reliable keep-last 100, a cmd_drive-sized JointState), the floor under any
  lockstep step, which takes several such hops;
- the ratio of the two;
- the protocol's floor (:mod:`protocol_floor`): steps/s of stand-in nodes that carry the same
  messages between the same processes and do nothing else;
- realtime command latency p50/p99 (recorder's receive time of ``cmd_drive`` minus its stamp);
- CPU per step of each process (:mod:`process_cpu`), real and floor, leader + 2.

Writes the "dds" section of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_dds.py [--steps N] [--realtime-seconds S] [--no-publish]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import yaml
from performance_page import publish_or_print, table
from process_cpu import RECORDER, measured, per_step
from protocol_floor import floor_rate, spin_until
from rclpy import init
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import JointState

from fwds_bringup.analysis.pipeline import analyse
from fwds_bringup.dds.env import check_confined, child_environment, free_domain
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.dds.recorder import Recording
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import Scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_sim.ros.qos import DATA_QOS
from fwds_sim.wire.contract import RunMode

PING, PONG = "/bench/ping", "/bench/pong"
# Three more followers round the default two: further back, and straight behind.
_EXTRA_FOLLOWERS = {
    "follower3": {"slot": {"distance": 3.8, "bearing_deg": -45.0},
                  "initial": {"x": 0.5, "y": 2.5, "theta_deg": 0.0, "phi_deg": 0.0}},
    "follower4": {"slot": {"distance": 3.8, "bearing_deg": 45.0},
                  "initial": {"x": 0.5, "y": -0.5, "theta_deg": 0.0, "phi_deg": 0.0}},
    "follower5": {"slot": {"distance": 2.5, "bearing_deg": 0.0},
                  "initial": {"x": 0.0, "y": 1.0, "theta_deg": 20.0, "phi_deg": 0.0}},
}


def scenario(followers: int, steps: int) -> Scenario:
    """The default scenario with ``followers`` (2 or 5) followers, cut to ``steps`` steps."""
    document = yaml.safe_load(resolve("default").read_text())
    document["timing"]["duration"] = steps * document["timing"]["dt"]
    if followers == 5:
        for name, entry in _EXTRA_FOLLOWERS.items():
            document["robots"][name] = {"follows": "leader", **entry}
    return parse_scenario(yaml.safe_dump(document), f"bench_{followers}_followers")


def lockstep_rate(followers: int, steps: int, folder: Path) -> float:
    """Lockstep steps/s of a run with ``followers`` followers."""
    recording = _lockstep(scenario(followers, steps), folder / f"lockstep_{followers}")
    return steps / recording.run_seconds


def _lockstep(run_scenario: Scenario, out: Path) -> Recording:
    """The recording of a lockstep run that ended well."""
    # One process per node, as the protocol floor's stand-ins run: the floor is that layout's.
    result = run(run_scenario, RunOptions(out, RunMode.LOCKSTEP, layout=Layout.PER_NODE))
    if result.status is not Status.OK or result.recording is None:
        msg = f"the lockstep run {run_scenario.name} ended {result.status.value}"
        raise SystemExit(msg)
    return result.recording


def lockstep_cpu(steps: int, folder: Path) -> dict[str, float]:
    """CPU seconds per process of a leader + 2 lockstep run of ``steps`` steps; the
    recorder's without the bag's analysis after the run (done again on the same bag, measured,
    and taken off)."""
    run_scenario = scenario(2, steps)
    recording, cpu = measured(lambda: _lockstep(run_scenario, folder / "run"))
    analysis = _empty(folder, "analysis")
    _, again = measured(lambda: analyse(recording.bag, analysis,
                                        run_scenario.convergence_threshold))
    cpu[RECORDER] -= again[RECORDER]
    return cpu


def floor_cpu(steps: int, folder: Path) -> dict[str, float]:
    """CPU seconds per process of the protocol floor for leader + 2 over ``steps`` steps."""
    return measured(lambda: floor_rate(scenario(2, steps), folder))[1]


def realtime_latency(seconds: float, folder: Path) -> dict[str, object]:
    """The ``latency`` entry of a realtime run's metrics, with ``missed_deadlines``."""
    steps = round(seconds / 0.01)
    result = run(scenario(2, steps), RunOptions(folder / "realtime", RunMode.REALTIME))
    if result.summary is None:
        msg = f"the realtime run ended {result.status.value}"
        raise SystemExit(msg)
    metrics = result.summary.metrics
    latency = metrics["latency"]
    assert isinstance(latency, dict)
    return {**latency, "missed_deadlines": metrics["missed_deadlines"]}


def _confine_this_process() -> dict[str, str]:
    """A free domain, DDS on loopback, for this process and its echo child."""
    env = child_environment(os.environ, free_domain(participants=2))
    check_confined(env)
    os.environ.update(env)
    return env


class _Forwarder:
    """An rclpy node that publishes on ``answer`` the bytes of each message on ``listen``
    (a raw subscription): two of them, crossed, bounce one message back and forth."""

    def __init__(self, name: str, listen: str, answer: str) -> None:
        # Not rclpy's SIGINT handler: it shuts the context down under a publishing callback.
        init(signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name)
        self.executor = EventsExecutor()
        self.executor.add_node(self.node)
        self.publisher = self.node.create_publisher(JointState, answer, DATA_QOS)
        self.received = 0
        self._subscription = self.node.create_subscription(JointState, listen, self._forward,
                                                           DATA_QOS, raw=True)

    def _forward(self, raw: bytes) -> None:
        self.received += 1
        self.publisher.publish(raw)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> None:
        """Spin until ``done()``; fail after ``timeout`` s."""
        spin_until(self.executor.spin_once, done, timeout, "ping-pong")

    def matched(self) -> bool:
        """Both ends of both topics have matched."""
        return (self.publisher.get_subscription_count() >= 1
                and self._subscription.get_publisher_count() >= 1)


def echo() -> None:
    """The child's side: bounce pings back until SIGINT."""
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda signum, frame: stop.set())
    forwarder = _Forwarder("bench_echo", PING, PONG)
    forwarder.spin_until(forwarder.matched, timeout=30.0)
    print("matched", flush=True)
    while not stop.is_set():
        forwarder.executor.spin_once(timeout_sec=0.05)
    try_shutdown()


def ping_pong_rate(seconds: float) -> float:
    """Round trips/s of a raw ping-pong with a child process."""
    env = _confine_this_process()
    child = subprocess.Popen([sys.executable, __file__, "--echo"], env=env,
                             stdout=subprocess.PIPE, text=True)
    try:
        forwarder = _Forwarder("bench_ping", PONG, PING)
        forwarder.spin_until(forwarder.matched, timeout=30.0)
        assert child.stdout is not None
        # Both ends must have matched both topics before the one message is sent, or it is lost.
        if child.stdout.readline().strip() != "matched":
            msg = "ping-pong: the echo process did not match"
            raise SystemExit(msg)
        forwarder.publisher.publish(serialize_message(
            JointState(name=["front_wheel", "front_steer"], velocity=[20.0, 0.5])))
        forwarder.spin_until(lambda: forwarder.received >= 500, timeout=30.0)  # warm-up
        start, before = time.perf_counter(), forwarder.received
        forwarder.spin_until(lambda: time.perf_counter() - start >= seconds, seconds + 30.0)
        return (forwarder.received - before) / (time.perf_counter() - start)
    finally:
        child.send_signal(signal.SIGINT)
        child.wait(timeout=30)
        try_shutdown()


def cpu_per_step(steps: int, folder: Path) -> dict[str, dict[str, float]]:
    """µs of CPU per step of each process, ``"real"`` and ``"floor"``, leader + 2: a run of
    ``steps`` minus one of a tenth as many, so start-up and teardown cancel."""
    short = steps // 10
    return {"real": per_step(lockstep_cpu(steps, _empty(folder, "cpu_long")),
                             lockstep_cpu(short, _empty(folder, "cpu_short")), steps - short),
            "floor": per_step(floor_cpu(steps, _empty(folder, "floor_cpu_long")),
                              floor_cpu(short, _empty(folder, "floor_cpu_short")),
                              steps - short)}


def _empty(folder: Path, name: str) -> Path:
    path = folder / name
    path.mkdir()
    return path


def _print_cpu(cpu: dict[str, dict[str, float]], steps: int) -> list[list[str]]:
    """Print the CPU per step of each process, floor and real; the same as the section's rows."""
    rows = []
    print(f"\nCPU per step, leader + 2 (a {steps}-step run minus a {steps // 10}-step one; "
          "the recorder without the analysis after the run):")
    print(f"{'process':<28} {'floor (us)':>12} {'real (us)':>12}")
    for name in sorted(cpu["real"], key=lambda n: -cpu["real"][n]):
        print(f"{name:<28} {cpu['floor'].get(name, 0.0):>12,.0f} {cpu['real'][name]:>12,.0f}")
        rows.append([name, f"{cpu['floor'].get(name, 0.0):,.0f}", f"{cpu['real'][name]:,.0f}"])
    print(f"{'all':<28} {sum(cpu['floor'].values()):>12,.0f} {sum(cpu['real'].values()):>12,.0f}")
    rows.append(["all", f"{sum(cpu['floor'].values()):,.0f}", f"{sum(cpu['real'].values()):,.0f}"])
    return rows


def body(rates: list[list[str]], trips: float, latency: dict[str, object],
         cpu: list[list[str]], args: argparse.Namespace) -> str:
    """The section's markdown: the printed figures, their ratios and what they are."""
    return "\n\n".join([
        f"Lockstep steps/s of `fwds run` over DDS ({args.steps} steps a run, timed from the "
        f"start gate to the end, each run in a domain of its own on loopback) beside the "
        f"protocol floor's (stand-in nodes that carry the same messages between the same "
        f"processes and do nothing else) and a raw rclpy ping-pong between two processes, "
        f"{trips:,.0f} round trips/s, all measured in this run; realtime command latency over "
        f"{args.realtime_seconds:g} s: p50 {latency['p50_ms']:.2f} ms, p99 "
        f"{latency['p99_ms']:.2f} ms, {latency['samples']} commands, "
        f"{latency['missed_deadlines']} later than {latency['deadline_ms']:.0f} ms.",
        table(["case", "steps/s", "protocol floor (steps/s)", "floor / lockstep",
               "round trips per lockstep step", "round trips per floor step"], rates),
        f"CPU per step of each process, leader + 2 (a {args.steps}-step run minus a "
        f"{args.steps // 10}-step one; the recorder without the analysis after the run):",
        table(["process", "floor (us)", "real (us)"], cpu),
        f"Measured with `./fwds-env python benchmarks/bench_dds.py --steps {args.steps} "
        f"--realtime-seconds {args.realtime_seconds:g} --ping-seconds {args.ping_seconds:g}`."])


def main() -> None:
    """Measure, print, and publish the section."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="lockstep steps per run")
    parser.add_argument("--realtime-seconds", type=float, default=10.0)
    parser.add_argument("--ping-seconds", type=float, default=5.0)
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section's markdown instead of writing it")
    parser.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo()
        return
    with tempfile.TemporaryDirectory(prefix="bench_dds_") as tmp:
        folder = Path(tmp)
        two = lockstep_rate(2, args.steps, folder)
        five = lockstep_rate(5, args.steps, folder)
        latency = realtime_latency(args.realtime_seconds, folder)
        floors = {n: floor_rate(scenario(n, args.steps), _empty(folder, f"floor_{n}"))
                  for n in (2, 5)}
        cpu = cpu_per_step(args.steps, folder)
    trips = ping_pong_rate(args.ping_seconds)
    print(f"\n{'case':<44} {'rate':>12}")
    print(f"{'lockstep, leader + 2 followers (steps/s)':<44} {two:>12,.0f}")
    print(f"{'lockstep, leader + 5 followers (steps/s)':<44} {five:>12,.0f}")
    print(f"{'raw rclpy ping-pong (round trips/s)':<44} {trips:>12,.0f}")
    print(f"{'ratio: round trips per lockstep step (+2)':<44} {trips / two:>12.1f}")
    print(f"{'ratio: round trips per lockstep step (+5)':<44} {trips / five:>12.1f}")
    rates = []
    for n, rate in ((2, two), (5, five)):
        floor = floors[n]
        print(f"{f'protocol floor, leader + {n} (steps/s)':<44} {floor:>12,.0f}")
        print(f"{f'ratio: floor / lockstep (+{n})':<44} {floor / rate:>12.1f}")
        print(f"{f'ratio: round trips per floor step (+{n})':<44} {trips / floor:>12.1f}")
        rates.append([f"lockstep, leader + {n} followers", f"{rate:,.0f}", f"{floor:,.0f}",
                      f"{floor / rate:.1f}", f"{trips / rate:.1f}", f"{trips / floor:.1f}"])
    print(f"realtime command latency over {args.realtime_seconds:g} s: "
          f"p50 {latency['p50_ms']:.2f} ms, p99 {latency['p99_ms']:.2f} ms, "
          f"{latency['samples']} commands, {latency['missed_deadlines']} later than "
          f"{latency['deadline_ms']:.0f} ms")
    markdown = body(rates, trips, latency, _print_cpu(cpu, args.steps), args)
    publish_or_print("dds", markdown, args.no_publish)


if __name__ == "__main__":
    main()
