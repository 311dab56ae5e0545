"""``fwds sim SCENARIO --out DIR``: the in-process batch run, recorded as a DDS run would be.

The closed loop runs in one process (``--engine numba``, the default: the compiled kernels;
``numpy``: the reference, within the engines' promise of docs/architecture.md), and ``DIR``
gets what ``fwds run`` writes: ``bag/`` (rosbag2, MCAP storage, every topic of the contract
with the scenario in its metadata), ``metrics.json`` (docs/metrics.schema.json), the four
panels of the paper's Figure 4 and the steering panel. Links (the scenario's ``links:``) run
on numpy, saying so. ``--no-figures`` draws no PNGs and does not load matplotlib, for scripts.
Exit code 1 if a follower diverged or anything touched (a contact), 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.verbs.common import (
    ENGINES,
    EXIT_FAILED,
    EXIT_OK,
    add_no_figures,
    controller_choices,
    load,
)

HELP = "in-process batch run (no DDS)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario file or shipped name")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--controller", choices=controller_choices(),
                        help="run every follower on this controller, default gains")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing bag in --out")
    add_no_figures(parser)
    parser.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                        help="batch simulator: numba (compiled, cached on disk) or numpy (the "
                             f"reference) (default: {ENGINES[0]})")


def main(args: argparse.Namespace) -> int:
    from fwds_kinematics.compiled.engine import Engine, start

    scenario = load(args.scenario, args.controller)
    RunDirectory(args.out).prepare(args.overwrite)
    # Simulating in a forked process while this one loads the writer and the analysis.
    simulation = start(Engine(args.engine), scenario.formation, scenario.initial, scenario.timing,
                       lambda message: print(f"fwds: note: {message}", file=sys.stderr),
                       scenario.links)
    from fwds_bringup.analysis import pipeline as outputs

    if args.figures:
        outputs.preload_figures()
    result = simulation()
    summary = outputs.write_all(scenario, result, args.out, figures=args.figures)
    for warning in outputs.feasibility_warnings(result):
        print(f"fwds: warning: {warning}", file=sys.stderr)
    print(summary.table())
    for note in summary.notes():
        print(f"fwds: note: {note}", file=sys.stderr)
    print(f"bag:     {summary.bag}\nmetrics: {summary.metrics_file}")
    if summary.figures:
        print("figures: " + ", ".join(str(p) for p in summary.figures))
    return EXIT_FAILED if summary.failed else EXIT_OK
