"""``fwds reproduce [--out DOCS]``: DOCS/reproduction.md and its figures, from the shipped
scenarios."""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import EXIT_OK

HELP = "the paper reproduced: DOCS/reproduction.md and its figures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("docs"), metavar="DOCS",
                        help="documentation directory (default: docs)")


def main(args: argparse.Namespace) -> int:
    from fwds_bringup.reproduction import runner as reproduction
    from fwds_kinematics.errors import ConfigError

    docs: Path = args.out
    if docs.exists() and not docs.is_dir():
        raise ConfigError(str(docs), "--out", "a directory (made if missing)", "a file")
    print(f"fwds reproduce: {len(reproduction.plan())} batch runs, "
          f"{reproduction.default_jobs()} at a time", flush=True)
    result = reproduction.reproduce(docs)
    print(f"document: {docs / reproduction.DOCUMENT}\nfigures:  "
          f"{len(result.findings.figures.all())} in {docs / reproduction.FIGURE_DIR}")
    return EXIT_OK
