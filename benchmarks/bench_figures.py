"""The matplotlib cost of a run's five PNGs (Figure 4 a-d and the steering panel), on the bag of
``fwds sim default``: matplotlib's import, each figure's drawing and its savefig; the five
written one after the other (the path runs take) against ``--jobs`` forked processes (the lever
tried), in wall and CPU seconds; and ``fwds report`` of the bag with figures and with
``--no-figures``, each in a fresh process. Medians of ``--repeats``, the two sides of each
ratio alternated so that the machine's load weighs on both alike.

Writes the "figures" section of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_figures.py [--repeats N] [--jobs J] [--no-publish]
"""

from __future__ import annotations

import argparse
import functools
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from performance_page import publish_or_print, table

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


def _cpu() -> float:
    """CPU seconds of this process and its reaped children (the forked workers)."""
    own, children = (resource.getrusage(who) for who in (resource.RUSAGE_SELF,
                                                         resource.RUSAGE_CHILDREN))
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def timed(action: Callable[[], object]) -> tuple[float, float]:
    """Wall and CPU seconds of one call of ``action``."""
    wall, cpu = time.perf_counter(), _cpu()
    action()
    return time.perf_counter() - wall, _cpu() - cpu


def median_seconds(action: Callable[[], object], repeats: int) -> float:
    """The median wall time (s) of ``action`` over ``repeats`` calls."""
    return statistics.median(timed(action)[0] for _ in range(repeats))


def import_seconds(repeats: int) -> float:
    """matplotlib's import (s) in a fresh interpreter that has numpy, median of ``repeats``."""
    return statistics.median(
        float(subprocess.run([sys.executable, "-c", _IMPORT], capture_output=True, text=True,
                             check=True).stdout) for _ in range(repeats))


def _draw(name: str, run: RunData, threshold: float) -> None:
    figures.run_figure(name, run, threshold).canvas.draw()


def _report(bag: Path, out: Path, *options: str) -> None:
    subprocess.run([sys.executable, "-m", "fwds_bringup.cli", "report", str(bag), "--out",
                    str(out), *options], capture_output=True, check=True,
                   env={**os.environ, "FWDS_NO_DAEMON": "1"})


def _pair(first: Callable[[], object], second: Callable[[], object],
          repeats: int) -> list[tuple[float, float]]:
    """Median (wall, CPU) seconds of ``first`` and of ``second``, called alternately."""
    times: list[list[tuple[float, float]]] = [[], []]
    for _ in range(repeats):
        times[0].append(timed(first))
        times[1].append(timed(second))
    return [(statistics.median(t[0] for t in side), statistics.median(t[1] for t in side))
            for side in times]


def body(rows: list[list[str]], args: argparse.Namespace) -> str:
    """The section's markdown: the printed figures, their ratios and what they are."""
    return "\n\n".join([
        f"matplotlib's cost of a run's five PNGs on the bag of `fwds sim default`, medians of "
        f"{args.repeats}: its import in a fresh interpreter that has numpy, each panel's build "
        f"and draw and its savefig, the five one after the other against {args.jobs} forked "
        f"processes (the ratio serial / forked, wall and CPU), and `fwds report` of the bag "
        f"with figures against `--no-figures` in a fresh process (the ratio with / without), "
        f"the two sides of each ratio alternated.",
        table(["case", "wall", "CPU", "ratio"], rows),
        f"Measured with `./fwds-env python benchmarks/bench_figures.py --repeats {args.repeats} "
        f"--jobs {args.jobs}`."])


def main() -> None:
    """Measure, print, and publish the section."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section's markdown instead of writing it")
    args = parser.parse_args()
    matplotlib_import = import_seconds(args.repeats)
    print(f"matplotlib import: {matplotlib_import:.3f} s")
    rows = [["matplotlib import", f"{matplotlib_import:.3f} s", "", ""]]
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
            rows += [[f"{name}: build+draw", f"{draw:.3f} s", "", ""],
                     [f"{name}: savefig", f"{save:.3f} s", "", ""]]
        (serial, serial_cpu), (forked, forked_cpu) = _pair(
            functools.partial(figures.write_run_figures, run, out, threshold=threshold),
            functools.partial(figures.write_run_figures, run, out, threshold=threshold,
                              jobs=args.jobs), args.repeats)
        print(f"five PNGs, serial: {serial:.3f} s ({serial_cpu:.3f} s CPU)")
        print(f"five PNGs, {args.jobs} forked processes: {forked:.3f} s ({forked_cpu:.3f} s "
              f"CPU)   serial / forked: {serial / forked:.2f}x wall, "
              f"{serial_cpu / forked_cpu:.2f}x CPU")
        rows += [["five PNGs, serial", f"{serial:.3f} s", f"{serial_cpu:.3f} s", ""],
                 [f"five PNGs, {args.jobs} forked processes", f"{forked:.3f} s",
                  f"{forked_cpu:.3f} s", f"serial / forked: {serial / forked:.2f}x wall, "
                  f"{serial_cpu / forked_cpu:.2f}x CPU"]]
        (drawn, _), (bare, _) = _pair(
            functools.partial(_report, out / "bag", out / "drawn"),
            functools.partial(_report, out / "bag", out / "bare", "--no-figures"),
            args.repeats)
    print(f"fwds report: {drawn:.3f} s; --no-figures: {bare:.3f} s   ratio {drawn / bare:.2f}x")
    rows += [["`fwds report D/bag --no-figures`", f"{bare:.3f} s", "", ""],
             ["`fwds report D/bag`", f"{drawn:.3f} s", "", f"{drawn / bare:.2f}x"]]
    markdown = body(rows, args)
    publish_or_print("figures", markdown, args.no_publish)


if __name__ == "__main__":
    main()
