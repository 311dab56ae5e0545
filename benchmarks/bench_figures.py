"""The matplotlib cost of a run's five PNGs (Figure 4 a-d and the steering panel), on the bag of
``fwds sim default``: matplotlib's import, each figure's drawing and its savefig, and the five
written one after the other (the old path) against forked processes (the path runs take), as
medians of several repeats, with their ratio.

    ./fwds-env python benchmarks/bench_figures.py [--repeats N] [--jobs J]
"""

from __future__ import annotations

import argparse
import functools
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from fwds_bringup.analysis import figures
from fwds_bringup.analysis.pipeline import write_all
from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.analysis.series import RunData
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import simulate

# numpy first: every run has it loaded before the figures, so it is not matplotlib's cost.
_IMPORT = """
import time, numpy
start = time.perf_counter()
import matplotlib.figure, matplotlib.backends.backend_agg
print(time.perf_counter() - start)
"""


def median_seconds(action: Callable[[], object], repeats: int) -> float:
    """The median wall time (s) of ``action`` over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def import_seconds(repeats: int) -> float:
    """matplotlib's import (s) in a fresh interpreter that has numpy, median of ``repeats``."""
    return statistics.median(
        float(subprocess.run([sys.executable, "-c", _IMPORT], capture_output=True, text=True,
                             check=True).stdout) for _ in range(repeats))


def _draw(name: str, run: RunData, threshold: float) -> None:
    figures.run_figure(name, run, threshold).canvas.draw()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=figures.default_jobs())
    args = parser.parse_args()
    print(f"matplotlib import: {import_seconds(args.repeats):.3f} s")
    scenario = load_scenario(resolve("default"))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        write_all(scenario, simulate(scenario.formation, scenario.initial, scenario.timing),
                  out, figures=False)
        run = read_run(out / "bag")
        threshold = scenario.convergence_threshold
        for name in figures.RUN_FIGURES:
            draw = median_seconds(functools.partial(_draw, name, run, threshold),
                                  args.repeats)
            panel = figures.run_figure(name, run, threshold)
            save = median_seconds(functools.partial(figures.save_figure, panel, out / "x.png"),
                                  args.repeats)
            print(f"{name:<26} build+draw {draw:.3f} s   savefig {save:.3f} s")
        # Alternated, so that the machine's load varies the same for both.
        serial, forked = [], []
        for _ in range(args.repeats):
            serial.append(median_seconds(
                lambda: figures.write_run_figures(run, out, threshold=threshold, jobs=1), 1))
            forked.append(median_seconds(
                lambda: figures.write_run_figures(run, out, threshold=threshold,
                                                  jobs=args.jobs), 1))
    old, new = statistics.median(serial), statistics.median(forked)
    print(f"five PNGs, serial (old path): {old:.3f} s")
    print(f"five PNGs, {args.jobs} forked processes: {new:.3f} s   "
          f"serial / forked: {old / new:.2f}x")


if __name__ == "__main__":
    main()
