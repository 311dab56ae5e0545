"""Batch simulator throughput, in robot-steps per second (a leader and 2 followers), on the
numpy reference and on the compiled (numba) engine, measured in the same run, with the ratio.

Runs the default scenario's formation (front_point controller) for 1 scenario and for 1,000
scenarios at once (initial follower positions spread at random): the scalar path (one call per
scenario; numpy timed on a sample and extrapolated) and the vectorised path (one call with
arrays of shape (1000,); numba spreads them over the cores). Then the compiled engine's
first-run cost: a fresh process with an empty kernel cache (it compiles), then one with the
cache just written (it loads).

Writes the "batch" section of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_batch.py [--steps N] [--scenarios B] [--no-publish]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
from performance_page import publish_or_print, table

from fwds_bringup.scenario.scenario import Scenario, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import Formation, InitialState, SimResult, Timing, simulate
from fwds_kinematics.state import Posture

Simulator = Callable[[Formation, InitialState, Timing], SimResult]
Row = tuple[str, float | None, float]
"""A case, its numpy and its numba robot-steps/s (numpy None where it is not run)."""

FIRST_RUN = """
import time
start = time.perf_counter()
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.compiled.driver import simulate_compiled
s = load_scenario(resolve("default")).with_duration(1.0)
simulate_compiled(s.formation, s.initial, s.timing)
from fwds_kinematics.batch import InitialState
from fwds_kinematics.state import Posture
import numpy as np
batch = InitialState(s.initial.leader, tuple(
    Posture.of(np.full(2, p.x), p.y, p.theta, p.phi) for p in s.initial.followers))
simulate_compiled(s.formation, batch, s.timing)
print(time.perf_counter() - start)
"""


def spread(scenario: Scenario, count: int, seed: int) -> InitialState:
    """The scenario's initial state with follower positions jittered by 0.3 m (1 sigma)."""
    rng = np.random.default_rng(seed)
    followers = tuple(
        Posture.of(p.x + rng.normal(0.0, 0.3, count), p.y + rng.normal(0.0, 0.3, count),
                   p.theta, p.phi)
        for p in scenario.initial.followers)
    return InitialState(scenario.initial.leader, followers)


def one_of(many: InitialState, i: int) -> InitialState:
    """Scenario ``i`` of a batch, as scalars."""
    return InitialState(many.leader, tuple(
        Posture.of(p.x[i], p.y[i], p.theta[i], p.phi[i]) for p in many.followers))


def robot_steps_per_second(run: Simulator, scenario: Scenario, initial: InitialState,
                           timing: Timing, batch: int, repeat: int = 1) -> float:
    """Robot-steps/s of ``run`` on ``batch`` scenarios (best of ``repeat`` calls)."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        run(scenario.formation, initial, timing)
        best = min(best, time.perf_counter() - start)
    robots = 1 + len(scenario.formation.followers)
    return robots * batch * (timing.steps + 1) / best


def one_by_one(run: Simulator, scenario: Scenario, many: InitialState, timing: Timing,
               count: int) -> float:
    """Robot-steps/s of ``count`` scalar calls, one scenario each."""
    start = time.perf_counter()
    for i in range(count):
        run(scenario.formation, one_of(many, i), timing)
    robots = 1 + len(scenario.formation.followers)
    return robots * count * (timing.steps + 1) / (time.perf_counter() - start)


def first_run_seconds() -> tuple[float, float]:
    """Seconds of a fresh process's first compiled runs (scalar and vectorised, import
    included) with an empty kernel cache, then with the cache it wrote."""
    with tempfile.TemporaryDirectory(prefix="fwds-numba-cache-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        times = [float(subprocess.run([sys.executable, "-c", FIRST_RUN], env=env, check=True,
                                      capture_output=True, text=True).stdout)
                 for _ in range(2)]
    return times[0], times[1]


def command(args: argparse.Namespace) -> str:
    """The command that measures these figures, every size spelled out."""
    return (f"./fwds-env python benchmarks/bench_batch.py --steps {args.steps} "
            f"--scenarios {args.scenarios} --scalar-sample {args.scalar_sample}"
            + (" --no-first-run" if args.no_first_run else ""))


def body(rows: list[Row], first_run: tuple[float, float] | None, args: argparse.Namespace,
         dt: float) -> str:
    """The section's markdown: the printed figures, their ratios and what they are."""
    cells = [[case, f"{numpy_rate:,.0f}" if numpy_rate is not None else "-",
              f"{numba_rate:,.0f}",
              f"{numba_rate / numpy_rate:.0f}x" if numpy_rate is not None else "-"]
             for case, numpy_rate, numba_rate in rows]
    if first_run is not None:
        cold, warm = first_run
        cells += [["numba first run, fresh process, empty cache (compiles)", "-",
                   f"{cold:.1f} s", "-"],
                  ["numba first run, fresh process, cache on disk", "-", f"{warm:.1f} s", "-"]]
    return "\n\n".join([
        f"Robot-steps/s of the batch simulator on the default scenario's leader and 2 followers "
        f"(front_point, dt {dt} s): the numpy reference beside the compiled engine "
        f"(`--engine numba`) in the same run, the ratio numba / numpy (the numpy one-by-one "
        f"figure timed on {args.scalar_sample} of the {args.scenarios} runs)"
        + ("; the last two rows are a fresh process's first compiled run (import, one scalar "
           "and one vectorised 1 s run), in seconds." if first_run is not None else "."),
        table(["case", "numpy", "numba", "ratio"], cells),
        f"Measured with `{command(args)}` ({os.cpu_count()} cores)."])


def main() -> None:
    """Measure, print, and publish the section."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="steps per run (dt = 0.01 s)")
    parser.add_argument("--scenarios", type=int, default=1000)
    parser.add_argument("--scalar-sample", type=int, default=10,
                        help="numpy scalar runs actually timed for the many-scenario figure")
    parser.add_argument("--no-first-run", action="store_true",
                        help="skip the compile-cost measurement (two fresh processes)")
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section's markdown instead of writing it")
    args = parser.parse_args()
    from fwds_kinematics.compiled.driver import simulate_compiled

    scenario = load_scenario(resolve("default"))
    timing = dataclasses.replace(scenario.timing, duration=args.steps * scenario.timing.dt)
    many = spread(scenario, args.scenarios, seed=1)
    simulate_compiled(scenario.formation, scenario.initial, timing)  # load the kernels
    simulate_compiled(scenario.formation, one_of(many, 0), timing)
    simulate_compiled(scenario.formation, many, timing)
    rows: list[Row] = [
        (f"1 scenario, scalar ({args.steps} steps)",
         robot_steps_per_second(simulate, scenario, scenario.initial, timing, 1),
         robot_steps_per_second(simulate_compiled, scenario, scenario.initial, timing, 1, 5)),
        (f"1 scenario, scalar ({100 * args.steps} steps)",
         None,
         robot_steps_per_second(simulate_compiled, scenario, scenario.initial,
                                dataclasses.replace(timing, duration=100 * timing.duration),
                                1, 3)),
        (f"{args.scenarios} scenarios, scalar (one by one)",
         one_by_one(simulate, scenario, many, timing, args.scalar_sample),
         one_by_one(simulate_compiled, scenario, many, timing, args.scenarios)),
        (f"{args.scenarios} scenarios, vectorised",
         robot_steps_per_second(simulate, scenario, many, timing, args.scenarios),
         robot_steps_per_second(simulate_compiled, scenario, many, timing, args.scenarios, 3)),
    ]
    print(f"batch throughput, leader + 2 followers, dt {timing.dt} s, {os.cpu_count()} cores")
    print(f"{'case':<40} {'numpy':>12} {'numba':>13} {'ratio':>7}")
    for case, numpy_rate, numba_rate in rows:
        reference = f"{numpy_rate:>12,.0f}" if numpy_rate is not None else f"{'-':>12}"
        ratio = f"{numba_rate / numpy_rate:>6.0f}x" if numpy_rate is not None else f"{'-':>7}"
        print(f"{case:<40} {reference} {numba_rate:>13,.0f} {ratio}")
    print("(robot-steps/s; the numpy one-by-one figure is timed on "
          f"{args.scalar_sample} runs)")
    first_run: tuple[float, float] | None = None
    if not args.no_first_run:
        first_run = cold, warm = first_run_seconds()
        print(f"numba first run in a fresh process (import, scalar + vectorised, 1 s): "
              f"{cold:.1f} s with an empty cache (compiles), {warm:.1f} s with it on disk")
    markdown = body(rows, first_run, args, timing.dt)
    publish_or_print("batch", markdown, args.no_publish)


if __name__ == "__main__":
    main()
