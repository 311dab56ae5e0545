"""The ``fwds`` command: thin subcommands, each a typed function returning an exit code.

Exit codes (DESIGN.md): 0 success, 1 the run failed or a follower diverged, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from fwds_bringup import outputs
from fwds_bringup.scenario import Scenario, load_scenario
from fwds_bringup.scenarios import resolve, shipped_names
from fwds_kinematics.batch import simulate
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.errors import ConfigError, FwdsError
from fwds_kinematics.follower import ControllerSpec

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _scenario(argument: str, controller: str | None) -> Scenario:
    scenario = load_scenario(resolve(argument))
    if controller is None:
        return scenario
    name = ControllerName(controller)
    law = LAWS[name]
    return scenario.with_controller(
        ControllerSpec(name, law.gains_type(), law.default_reference))


def sim(scenario_arg: str, out: Path, controller: str | None, overwrite: bool) -> int:
    """``fwds sim``: the in-process batch run, recorded as a DDS run would be."""
    scenario = _scenario(scenario_arg, controller)
    outputs.prepare(out, overwrite)
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    summary = outputs.write_all(scenario, result, out)
    print(summary.table())
    print(f"bag:     {summary.bag}\nmetrics: {summary.metrics_file}")
    print("figures: " + ", ".join(str(p) for p in summary.figures))
    return EXIT_FAILED if summary.any_diverged else EXIT_OK


def scenarios() -> int:
    """``fwds scenarios``: list the shipped scenarios."""
    for name in shipped_names():
        print(name)
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="fwds", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    sim_parser = commands.add_parser("sim", help="in-process batch run (no DDS)")
    sim_parser.add_argument("scenario", help="scenario file or shipped name")
    sim_parser.add_argument("--out", type=Path, required=True, help="output directory")
    sim_parser.add_argument("--controller", choices=[n.value for n in ControllerName],
                            help="run every follower on this controller, default gains")
    sim_parser.add_argument("--overwrite", action="store_true",
                            help="replace an existing bag in --out")
    commands.add_parser("scenarios", help="list the shipped scenarios")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fwds`` console script."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "sim":
            return sim(args.scenario, args.out, args.controller, args.overwrite)
        return scenarios()
    except ConfigError as error:
        print(f"fwds: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FwdsError as error:
        print(f"fwds: failed: {error}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
