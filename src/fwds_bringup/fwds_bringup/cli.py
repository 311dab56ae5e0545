"""The ``fwds`` command: the parser, built from :mod:`fwds_bringup.verbs`, and :func:`main`, the
one place where errors become exit codes."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Collection, Sequence
from typing import Protocol

from fwds_bringup.bag.errors import BagError
from fwds_bringup.daemon import SERVED_VERBS
from fwds_bringup.verbs import (
    base_station,
    daemon,
    info,
    param,
    recontrol,
    replay,
    report,
    reproduce,
    run,
    scenario,
    sim,
    sweep,
    view,
)
from fwds_bringup.verbs.common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK
from fwds_kinematics.errors import ConfigError, FwdsError

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_OK", "build_parser", "main", "run_here"]


class Verb(Protocol):
    """What a module of :mod:`fwds_bringup.verbs` provides."""

    HELP: str

    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def main(self, args: argparse.Namespace) -> int: ...


VERBS: dict[str, Verb] = {
    "sim": sim, "run": run, "base-station": base_station, "report": report, "info": info,
    "recontrol": recontrol, "replay": replay, "view": view, "param": param,
    "reproduce": reproduce, "scenario": scenario, "sweep": sweep, "daemon": daemon,
}
"""The verbs, in the order ``fwds --help`` lists them."""

RENAMED: dict[str, tuple[str, ...]] = {"scenarios": ("scenario", "list"),
                                       "base": ("base-station",)}
"""Old verbs, kept for one release: each runs as its new spelling, saying so."""

DESCRIPTION = """\
Leader-follower formation control of car-like robots with front-wheel driving and
steering (FWDS): simulate a scenario in-process, or run it over ROS 2 DDS with one
process per robot and controller; record every run to a rosbag2 bag (MCAP storage);
report metrics and figures from any bag; replay a bag or drive a new controller
with its recorded inputs.

SCENARIO is a shipped name (see `fwds scenario list`) or a path to a scenario YAML file."""

EPILOG = """\
outputs (in --out DIR):
  bag/                     the rosbag2 recording (metadata.yaml + MCAP) of sim, run and
                           recontrol, with the scenario in its metadata
  metrics.json             per follower: convergence, errors, saturation, divergence
  fig4*.png, fig_steering.png
                           the paper's Figure 4 panels and the steering angles
  report.html, report.md   the report page (report; several bags: one DIR/<label>/ each,
                           plus compare_*.png)
  comparison.json          recontrol: the new commands against the recorded ones
  params/, logs/           run and recontrol: each node's parameters and output
  reproduce writes DOCS/reproduction.md and its figures in DOCS/reproduction/.

exit codes:
  0    success
  1    the run failed or a follower diverged
  2    bad input: the message names the file, the field and what is allowed
  130  interrupted by Ctrl-C (a run stopped by signal N: 128+N)

`fwds VERB --help` shows a verb's options."""


def _verb_lines() -> str:
    width = max(map(len, VERBS))
    return "\n".join(f"  {name:<{width}}  {verb.HELP}" for name, verb in VERBS.items())


def build_parser(verbs: Collection[str] | None = None) -> argparse.ArgumentParser:
    """The parser of ``fwds``, every verb listed; the arguments only of ``verbs`` (default:
    every verb), as building them imports what their choices come from."""
    parser = argparse.ArgumentParser(
        prog="fwds", usage="%(prog)s [-h] VERB [ARGUMENTS...]",
        description=f"{DESCRIPTION}\n\nverbs:\n{_verb_lines()}", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    # Listed in the description: argparse's own list wraps the longer verb names.
    commands = parser.add_subparsers(dest="command", required=True, metavar="VERB",
                                     help=argparse.SUPPRESS)
    for name, verb in VERBS.items():
        verb_parser = commands.add_parser(name, help=verb.HELP, prog=f"fwds {name}")
        if verbs is None or name in verbs:
            verb.add_arguments(verb_parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fwds`` console script: run the verb (in a worker of this
    workspace's daemon when one serves it, :mod:`fwds_bringup.daemon`), return its exit code."""
    arguments = sys.argv[1:] if argv is None else list(argv)
    if arguments[:1] and arguments[0] in RENAMED:
        new = RENAMED[arguments[0]]
        print(f"fwds: note: `fwds {arguments[0]}` is now `fwds {' '.join(new)}`; the old name "
              "goes in the next release", file=sys.stderr)
        arguments = [*new, *arguments[1:]]
    if arguments[:1] and arguments[0] in SERVED_VERBS:
        from fwds_bringup.daemon import client

        try:
            served = client.delegate(arguments)
        except client.DaemonError as error:
            print(f"fwds: failed: the daemon: {error}", file=sys.stderr)
            return EXIT_FAILED
        if served is not None:
            return served
    return run_here(arguments)


def run_here(arguments: Sequence[str]) -> int:
    """Run the verb ``arguments`` name in this process; its exit code."""
    # fwds has no options of its own, so a verb comes first: build only its arguments, and
    # `fwds --help` or a mistyped verb is answered without importing numpy.
    args = build_parser(arguments[:1]).parse_args(arguments)
    try:
        return VERBS[args.command].main(args)
    except (ConfigError, BagError) as error:
        print(f"fwds: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FwdsError as error:  # a run that failed (dds.errors.RunError), or another failure
        print(f"fwds: failed: {error}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
