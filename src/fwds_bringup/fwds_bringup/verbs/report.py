"""``fwds report BAG... --out DIR``: metrics.json, the figures and the report page from recorded
bags (several: each in ``DIR/<label>``, plus comparison figures); a bag cut short is reported
up to where it ends, with a warning.

From the bags alone, each at the convergence threshold of the scenario it carries: the same
``metrics.json`` and figures as the run that recorded it wrote, ``report.html`` (the figures
embedded: one file to mail) and ``report.md``. With several bags (controllers, or FWDS against
conventional) each one's outputs go to ``DIR/<label>/`` (``--label``, one per bag, else each
bag's run directory name) and ``DIR`` gets side-by-side figures. A bag cut short (its recorder
killed: no MCAP footer, often no ``metadata.yaml``) is reported up to its last complete chunk,
with the ``scenario.yaml`` left beside it if its metadata is lost. A missing or damaged bag, or
one lacking topics a report needs, exits 2 naming them; a diverged follower exits 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fwds_bringup.verbs.common import EXIT_FAILED, EXIT_OK, add_no_figures

HELP = "metrics, figures and a report page from one or several bags"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, nargs="+",
                        help="rosbag2 directory or .mcap file of a run")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--label", nargs="+", metavar="NAME",
                        help="one name per bag (default: each bag's run directory)")
    add_no_figures(parser)


def main(args: argparse.Namespace) -> int:
    from fwds_bringup.analysis import pipeline as outputs

    summary = outputs.report(args.bag, args.out, args.label, figures=args.figures)
    for warning in summary.warnings:
        print(f"fwds: warning: {warning}", file=sys.stderr)
    print(summary.table())
    for note in (note for run in summary.runs.values() for note in run.notes()):
        print(f"fwds: note: {note}", file=sys.stderr)
    for label, run in summary.runs.items():
        drawn = "; figures " + ", ".join(str(p) for p in run.figures) if run.figures else ""
        print(f"{label}: metrics {run.metrics_file}{drawn}")
    if summary.comparison:
        print("comparison: " + ", ".join(str(p) for p in summary.comparison))
    print("report: " + ", ".join(str(p) for p in summary.pages))
    return EXIT_FAILED if summary.failed else EXIT_OK
