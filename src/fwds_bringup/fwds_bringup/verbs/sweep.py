"""``fwds sweep SPEC.yaml --out DIR``: a study over any scenario fields and controllers, one
Parquet row per case (``DIR/results.parquet``), with its maps and page; ``fwds sweep report
DIR`` draws them again from the Parquet alone.

The spec names a base scenario, its axes (any field by its dotted path: a grid, a list, or
seeded uniform or Latin-hypercube samples) and the controllers to compare
(:mod:`fwds_bringup.sweep.spec`); each case runs on the batch engine, in chunks, in this
process, ``--workers N`` or on Dask (``--dask ADDRESS``, or ``--dask local:N`` for a
LocalCluster; :mod:`fwds_bringup.sweep.runner`), and its row gives its axis
values, controller, convergence, errors, peak commands, saturation, blow-up, divergence and
jams worst over its followers, or the error that stopped it (:mod:`fwds_bringup.sweep.rows`).
Progress goes to stderr (redrawn on a terminal). Ctrl-C keeps every finished chunk and
``--resume`` runs only the rest, the same Parquet as an uninterrupted sweep. At the end, for
every pair of axes a map per controller of the convergence time (the region of attraction),
for every axis curves with their spread, and ``DIR/report.html`` with them
(:mod:`fwds_bringup.sweep.report`). A bad spec (a field, a path the scenario lacks, a value it
refuses) exits 2 naming it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import ENGINES, EXIT_OK
from fwds_kinematics.errors import ConfigError

HELP = "a study over scenario fields and controllers, into Parquet"
REPORT = "report"
"""``fwds sweep report DIR``: the figures and page again."""


def _workers(text: str) -> int:
    value = int(text)
    if value < 1:
        msg = f"a whole number >= 1, got {text}"
        raise argparse.ArgumentTypeError(msg)
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", help=f"the sweep's YAML spec, or {REPORT} (then DIR)")
    parser.add_argument("folder", type=Path, nargs="?", metavar="DIR",
                        help=f"with {REPORT}: a sweep's --out")
    parser.add_argument("--out", type=Path, help="output directory (needed to run a spec)")
    parser.add_argument("--workers", type=_workers, default=1, metavar="N",
                        help="local worker processes (default: 1, this one)")
    parser.add_argument("--dask", metavar="ADDRESS|local:N",
                        help="run the chunks on the Dask scheduler at ADDRESS "
                             "(tcp://HOST:PORT), or on a LocalCluster of N processes")
    parser.add_argument("--resume", action="store_true",
                        help="run only the chunks a sweep in --out has not finished")
    parser.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                        help=f"the batch engine (default: {ENGINES[0]})")


def main(args: argparse.Namespace) -> int:
    import time

    from fwds_bringup.sweep.report import draw
    from fwds_bringup.sweep.runner import RESULTS, SweepOptions, progress_printer, sweep
    from fwds_bringup.sweep.spec import load_spec
    from fwds_kinematics.compiled.engine import Engine

    if args.spec == REPORT:
        if args.folder is None or not (args.folder / RESULTS).is_file():
            raise ConfigError("fwds sweep report", "DIR", f"a sweep's --out (with {RESULTS})",
                              None if args.folder is None else str(args.folder))
        print(f"fwds sweep report: {len(draw(args.folder))} files in {args.folder}")
        return EXIT_OK
    if args.out is None or args.folder is not None:
        raise ConfigError("fwds sweep", "--out", "SPEC --out DIR (or: report DIR)",
                          args.folder or None)
    spec = load_spec(Path(args.spec))
    begin = time.perf_counter()
    options = SweepOptions(args.out, args.workers, args.resume, Engine(args.engine), args.dask)
    result = sweep(spec, options, progress_printer())
    print(f"fwds sweep: {result.rows} cases ({result.failed} failed; {result.ran} run now) in "
          f"{time.perf_counter() - begin:.1f} s: {result.results}", flush=True)
    drawn = draw(args.out)
    print(f"fwds sweep: report {drawn[-1]} ({len(drawn) - 1} figures)", flush=True)
    return EXIT_OK
