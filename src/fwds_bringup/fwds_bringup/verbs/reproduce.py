"""``fwds reproduce [--out DOCS]``: DOCS/reproduction.md and its figures, from the shipped
scenarios.

The paper's simulation under its printed controller and the three corrected ones, Table 1 row
by row beside our experiment run, the Figure 4 panels, and the jamming comparison: batch runs
of ``paper_simulation``, ``paper_experiment`` and ``jamming_comparison``, two at a time, every
number read from their bags. ``make reproduction`` regenerates the checked-in
docs/reproduction.md, which a test keeps equal to what this makes. ``--out`` may be left out
only at the root of the fwds repository (the page then goes to its ``docs/``): anywhere else it
would write a ``docs/`` of its own in the working directory.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import EXIT_OK

HELP = "the paper reproduced: DOCS/reproduction.md and its figures"


REPOSITORY_DOCS = Path("docs")
"""``--out``'s default at the root of the repository, which holds ``docs/reproduction.md``."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=None, metavar="DOCS",
                        help="documentation directory (default: docs, at the root of the fwds "
                             "repository only)")


def main(args: argparse.Namespace) -> int:
    from fwds_bringup.reproduction import runner as reproduction
    from fwds_kinematics.errors import ConfigError

    docs: Path | None = args.out
    if docs is None:
        if not (REPOSITORY_DOCS / reproduction.DOCUMENT).is_file():
            raise ConfigError("--out", "--out", "a documentation directory (docs is the "
                              "default only at the root of the fwds repository)", None)
        docs = REPOSITORY_DOCS
    if docs.exists() and not docs.is_dir():
        raise ConfigError(str(docs), "--out", "a directory (made if missing)", "a file")
    print(f"fwds reproduce: {len(reproduction.plan())} batch runs, "
          f"{reproduction.default_jobs()} at a time", flush=True)
    result = reproduction.reproduce(docs)
    print(f"document: {docs / reproduction.DOCUMENT}\nfigures:  "
          f"{len(result.findings.figures.all())} in {docs / reproduction.FIGURE_DIR}")
    return EXIT_OK
