"""The mpc law's cost: one control step beside the front-point law's, measured in the same run
with the ratio; a batch run of the default scenario on each; and a realtime run over DDS at
the scenario's 50 Hz, its solve times against the control period.

The step: :func:`fwds_kinematics.follower.control` from the paper's follower start, the
planner warm-started from its previous step (what it does every step of a run), medians of
many calls; alone, and planning clear of two other robots and two posts. The realtime run:
``fwds run`` (one process, loopback), its metrics.json's ``planner`` (each solve's wall time
in the controller node) and ``missed_deadlines``.

Writes the "mpc" section of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_mpc.py [--calls N] [--seconds S] [--no-publish]
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from performance_page import publish_or_print, table

from fwds_bringup.analysis.metrics_model import read_metrics
from fwds_bringup.dds.env import free_domain
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import Scenario, default_controller, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import simulate
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.follower import FollowerMemory, control, start
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.obstacles import CircleObstacle
from fwds_kinematics.safety import PAIR_SHARE, Neighbour, SafetySpec, Surroundings
from fwds_sim.wire.contract import RunMode

POSTS = (CircleObstacle(3.0, 3.0, 0.5), CircleObstacle(3.0, -1.0, 0.5))
"""Two posts near the default scenario's start for the crowded step to keep clear of."""


def _on(law: ControllerName, seconds: float | None = None) -> Scenario:
    scenario = load_scenario(resolve("default")).with_controller(default_controller(law))
    return scenario if seconds is None else scenario.with_duration(seconds)


def step_us(law: ControllerName, calls: int, crowded: bool = False) -> float:
    """Median µs of one control step of follower1 at the default scenario's start, the
    planner warm from the step before; ``crowded``: with the safety filter's view of the
    leader, follower2 and :data:`POSTS` to plan clear of."""
    scenario = _on(law)
    spec = scenario.formation.followers[0]
    own = scenario.initial.followers[0]
    leader = LeaderMotion(scenario.initial.leader, np.asarray(1.0), np.asarray(0.0),
                          scenario.formation.leader.robot.wheelbase)
    other = scenario.formation.followers[1]
    around = Surroundings(SafetySpec(margin=0.1), (
        Neighbour(scenario.formation.leader.name, scenario.formation.leader.robot, leader,
                  0.0),
        Neighbour(other.name, other.robot, LeaderMotion(
            scenario.initial.followers[1], np.asarray(1.0), np.asarray(0.0),
            other.robot.wheelbase), PAIR_SHARE)), POSTS) if crowded else None
    memory: FollowerMemory = start(spec, leader, own)
    dt = scenario.timing.dt
    times = []
    for _ in range(calls):
        begin = time.perf_counter()
        _, memory, _ = control(spec, memory, leader, own, dt, around=around)
        times.append(time.perf_counter() - begin)
    return 1e6 * statistics.median(times)


def batch_seconds(law: ControllerName, seconds: float) -> float:
    scenario = _on(law, seconds)
    begin = time.perf_counter()
    simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    return time.perf_counter() - begin


def realtime(seconds: float, layout: Layout) -> list[list[str]]:
    """The realtime run's rows in ``layout``: each follower's solves against the control
    period, and the commands later than it."""
    scenario = _on(ControllerName.MPC, seconds)
    period_ms = 1e3 / scenario.rates.controller_hz
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "run"
        result = run(scenario, RunOptions(out, RunMode.REALTIME, free_domain(participants=10),
                                          layout=layout, figures=False))
        if result.status is not Status.OK:
            raise SystemExit(f"the realtime run ended {result.status}")
        metrics = read_metrics(out / "metrics.json")
    rows = []
    for name, follower in metrics["followers"].items():
        planner = follower["planner"]
        p50, p99, most = (1e3 * (v if v is not None else math.nan) for v in (
            planner["solve_time_p50_s"], planner["solve_time_p99_s"],
            planner["solve_time_max_s"]))
        rows.append([layout.value, name, str(planner["solves"]), f"{p50:.1f}", f"{p99:.1f}",
                     f"{most:.1f}", f"{p99 / period_ms:.2f}", str(planner["fallbacks"]),
                     "yes" if follower["converged"] else "no"])
    latency = metrics.get("latency")
    late = metrics.get("missed_deadlines")
    commands = latency["samples"] if latency is not None else 0
    rows.append([layout.value, "commands later than a period", f"{late} of {commands}", "", "",
                 "", "", "", ""])
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=500)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--no-publish", action="store_true")
    args = parser.parse_args()
    closed, planned = (step_us(law, args.calls) for law in (ControllerName.FRONT_POINT,
                                                             ControllerName.MPC))
    crowded = step_us(ControllerName.MPC, args.calls, crowded=True)
    batch = [batch_seconds(law, args.seconds) for law in (ControllerName.FRONT_POINT,
                                                          ControllerName.MPC)]
    period_ms = 1e3 / _on(ControllerName.MPC).rates.controller_hz
    body = "\n\n".join([
        table(["control step", "µs (median)", "against front_point"],
              [["front_point", f"{closed:.0f}", "1.00"],
               ["mpc (warm)", f"{planned:.0f}", f"{planned / closed:.1f}"],
               ["mpc (warm), clear of 2 robots and 2 posts", f"{crowded:.0f}",
                f"{crowded / closed:.1f}"]]),
        f"The default scenario's first {args.seconds:g} s in batch (numpy, two followers, a "
        f"control step every {_on(ControllerName.MPC).timing.dt:g} s): {batch[0]:.2f} s on "
        f"front_point, {batch[1]:.2f} s on mpc (a ratio of {batch[1] / batch[0]:.0f}).",
        f"The same {args.seconds:g} s in realtime over DDS, the controllers at "
        f"{1e3 / period_ms:g} Hz (a period of {period_ms:g} ms), a process per node (the "
        "default for two followers) and every node in one process, whose executor answers "
        "the two followers one after the other; solve times are wall time in the controller "
        "node:",
        table(["layout", "follower", "solves", "p50 ms", "p99 ms", "max ms", "p99 / period",
               "fallbacks", "converged"],
              [*realtime(args.seconds, Layout.PER_NODE),
               *realtime(args.seconds, Layout.SINGLE)])])
    publish_or_print("mpc", body, args.no_publish)


if __name__ == "__main__":
    main()
