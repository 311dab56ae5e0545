"""The ``fwds`` command: thin subcommands, each a typed function returning an exit code.

Exit codes (DESIGN.md): 0 success, 1 the run failed or a follower diverged, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from fwds_bringup.analysis import pipeline as outputs
from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.info import bag_info
from fwds_bringup.bag.reader import read_bag
from fwds_bringup.bag.schedule import ReplayOptions, plan_replay
from fwds_bringup.dds.env import MAX_DOMAIN_ID
from fwds_bringup.launch.graph import RunMode
from fwds_bringup.scenario.scenario import Scenario, default_controller, load_scenario
from fwds_bringup.scenario.shipped import resolve, shipped_names
from fwds_kinematics.batch import simulate
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.errors import ConfigError, FwdsError
from fwds_kinematics.reference import ReferenceKind

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _scenario(argument: str, controller: str | None) -> Scenario:
    scenario = load_scenario(resolve(argument))
    if controller is None:
        return scenario
    return scenario.with_controller(default_controller(ControllerName(controller)))


def sim(scenario_arg: str, out: Path, controller: str | None, overwrite: bool) -> int:
    """``fwds sim``: the in-process batch run, recorded as a DDS run would be."""
    scenario = _scenario(scenario_arg, controller)
    outputs.prepare(out, overwrite)
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    summary = outputs.write_all(scenario, result, out)
    for warning in outputs.feasibility_warnings(result):
        print(f"fwds: warning: {warning}", file=sys.stderr)
    print(summary.table())
    print(f"bag:     {summary.bag}\nmetrics: {summary.metrics_file}")
    print("figures: " + ", ".join(str(p) for p in summary.figures))
    return EXIT_FAILED if summary.any_diverged else EXIT_OK


def run_command(scenario_arg: str, out: Path, mode: str, domain_id: int | None,
                controller: str | None, overwrite: bool) -> int:
    """``fwds run``: the scenario over DDS, one process per node, recorded and analysed."""
    # Here, not at the top: only this subcommand needs rclpy (and its libraries) loaded.
    from fwds_bringup.dds.orchestrator import Status, run

    result = run(_scenario(scenario_arg, controller), out, RunMode(mode), domain_id,
                 overwrite=overwrite)
    if result.status is Status.INTERRUPTED:
        assert result.signal is not None
        return 128 + result.signal  # the shell's convention for "ended by this signal"
    return EXIT_OK if result.status is Status.OK else EXIT_FAILED


def _domain_id(text: str) -> int:
    value = int(text)
    if not 0 <= value <= MAX_DOMAIN_ID:
        msg = f"expected 0..{MAX_DOMAIN_ID}, found {value}"
        raise argparse.ArgumentTypeError(msg)
    return value


def scenarios() -> int:
    """``fwds scenarios``: list the shipped scenarios."""
    for name in shipped_names():
        print(name)
    return EXIT_OK


def report(bags: Sequence[Path], out: Path, labels: Sequence[str] | None) -> int:
    """``fwds report``: metrics.json, the figures and the report page from recorded bags
    (several: each in ``out/<label>``, plus comparison figures); a bag cut short is reported
    up to where it ends, with a warning."""
    try:
        summary = outputs.report(bags, out, labels)
    except BagError as error:
        print(f"fwds: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for warning in summary.warnings:
        print(f"fwds: warning: {warning}", file=sys.stderr)
    print(summary.table())
    for label, run in summary.runs.items():
        print(f"{label}: metrics {run.metrics_file}; figures "
              + ", ".join(str(p) for p in run.figures))
    if summary.comparison:
        print("comparison: " + ", ".join(str(p) for p in summary.comparison))
    print("report: " + ", ".join(str(p) for p in summary.pages))
    return EXIT_FAILED if summary.any_diverged else EXIT_OK


def info(bag: Path) -> int:
    """``fwds info``: topics, types, counts, duration, start and end, storage of a bag."""
    print(bag_info(bag).text())
    return EXIT_OK


def recontrol(bag: Path, follower: str, out: Path, controller: str | None,
              gains: Sequence[tuple[str, str]], reference: str | None, domain_id: int | None,
              overwrite: bool) -> int:
    """``fwds recontrol``: a bag's recorded inputs into a fresh controller (open loop)."""
    from fwds_bringup.dds import recontrol as rc
    from fwds_bringup.dds.orchestrator import Status

    try:
        plan = rc.plan(bag, follower, None if controller is None else ControllerName(controller),
                       gains, None if reference is None else ReferenceKind(reference))
    except BagError as error:
        print(f"fwds: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    result = rc.recontrol(plan, out, domain_id, overwrite=overwrite)
    if result.status is Status.INTERRUPTED:
        assert result.signal is not None
        return 128 + result.signal
    return EXIT_OK if result.status is Status.OK else EXIT_FAILED


def replay(bag: Path, options: ReplayOptions, domain_id: int | None) -> int:
    """``fwds replay``: re-publish a bag over loopback DDS with its original timing."""
    from fwds_bringup.dds import player

    try:
        plan = plan_replay(read_bag(bag), options)
    except BagError as error:
        print(f"fwds: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    domain = player.replay_domain(domain_id)
    print(f"fwds replay: {len(plan.messages)} messages on {len(plan.topics)} topics, "
          f"{plan.period:.3f} s a pass, domain {domain}", flush=True)
    result = player.play(plan, options.loop, domain)
    print(f"fwds replay: published {result.published} messages", flush=True)
    return EXIT_OK


def reproduce(docs: Path) -> int:
    """``fwds reproduce``: DOCS/reproduction.md and its figures, from the shipped scenarios."""
    from fwds_bringup.reproduction import runner as reproduction

    if docs.exists() and not docs.is_dir():
        raise ConfigError(str(docs), "--out", "a directory (made if missing)", "a file")
    print(f"fwds reproduce: {len(reproduction.plan())} batch runs, "
          f"{reproduction.default_jobs()} at a time", flush=True)
    result = reproduction.reproduce(docs)
    print(f"document: {docs / reproduction.DOCUMENT}\nfigures:  "
          f"{len(result.findings.figures.all())} in {docs / reproduction.FIGURE_DIR}")
    return EXIT_OK


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0 or value == float("inf"):
        msg = f"expected a finite number > 0, found {text}"
        raise argparse.ArgumentTypeError(msg)
    return value


def _non_negative(text: str) -> float:
    value = float(text)
    if not 0 <= value < float("inf"):
        msg = f"expected a finite number >= 0, found {text}"
        raise argparse.ArgumentTypeError(msg)
    return value


def _pair(separator: str, form: str) -> Callable[[str], tuple[str, str]]:
    """An argument type for ``LEFT<separator>RIGHT``, both sides non-empty; ``form`` shows it."""
    def parse(text: str) -> tuple[str, str]:
        left, sep, right = text.partition(separator)
        if not sep or not left or not right:
            msg = f"expected {form}, found {text!r}"
            raise argparse.ArgumentTypeError(msg)
        return left, right
    return parse


_gain = _pair("=", "NAME=VALUE")
_remap = _pair(":=", "FROM:=TO")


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
    run_parser = commands.add_parser("run", help="one process per node over DDS, recorded")
    run_parser.add_argument("scenario", help="scenario file or shipped name")
    run_parser.add_argument("--out", type=Path, required=True, help="output directory")
    run_parser.add_argument("--mode", choices=[m.value for m in RunMode],
                            default=RunMode.LOCKSTEP.value,
                            help="lockstep: sim time, deterministic (default); realtime: "
                                 "wall-clock rates")
    run_parser.add_argument("--domain-id", type=_domain_id, metavar="N",
                            help="ROS_DOMAIN_ID of the run (default: a free one)")
    run_parser.add_argument("--controller", choices=[n.value for n in ControllerName],
                            help="run every follower on this controller, default gains")
    run_parser.add_argument("--overwrite", action="store_true",
                            help="replace an existing run in --out")
    report_parser = commands.add_parser("report", help="metrics, figures and a report page "
                                                       "from one or several bags")
    report_parser.add_argument("bag", type=Path, nargs="+",
                               help="rosbag2 directory or .mcap file of a run")
    report_parser.add_argument("--out", type=Path, required=True, help="output directory")
    report_parser.add_argument("--label", nargs="+", metavar="NAME",
                               help="one name per bag (default: each bag's run directory)")
    info_parser = commands.add_parser("info", help="what a bag holds (like ros2 bag info)")
    info_parser.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    recontrol_parser = commands.add_parser(
        "recontrol", help="a bag's inputs into a fresh controller, its commands compared",
        description="Drive one new follower controller in lockstep with a bag's recorded "
                    "leader posture and follower states, record its commands and compare them "
                    "with the recorded ones. Open loop: the follower's states are the "
                    "recorded ones, the new commands do not move it.")
    recontrol_parser.add_argument("bag", type=Path,
                                  help="bag of fwds sim or a lockstep fwds run")
    recontrol_parser.add_argument("--follower", required=True, metavar="NAME",
                                  help="the follower whose controller is replaced")
    recontrol_parser.add_argument("--out", type=Path, required=True, help="output directory")
    recontrol_parser.add_argument("--controller", choices=[n.value for n in ControllerName],
                                  help="this law at its default gains and reference (default: "
                                       "the recorded law, gains and reference)")
    recontrol_parser.add_argument("--gain", type=_gain, nargs="+", default=[],
                                  metavar="NAME=VALUE", help="gains of the law to change")
    recontrol_parser.add_argument("--reference", choices=[k.value for k in ReferenceKind],
                                  help="reference the law tracks")
    recontrol_parser.add_argument("--domain-id", type=_domain_id, metavar="N",
                                  help="ROS_DOMAIN_ID (default: a free one)")
    recontrol_parser.add_argument("--overwrite", action="store_true",
                                  help="replace an earlier recontrol's bag in --out")
    replay_parser = commands.add_parser("replay", help="re-publish a bag over loopback DDS")
    replay_parser.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    replay_parser.add_argument("--rate", type=_positive, default=1.0, metavar="R",
                               help="speed factor (default 1)")
    replay_parser.add_argument("--loop", action="store_true", help="repeat until Ctrl-C")
    replay_parser.add_argument("--topics", nargs="+", default=[], metavar="T",
                               help="only these topics")
    replay_parser.add_argument("--exclude", nargs="+", default=[], metavar="T",
                               help="not these topics")
    replay_parser.add_argument("--start-offset", type=_non_negative, default=0.0, metavar="S",
                               help="skip the bag's first S seconds")
    replay_parser.add_argument("--clock", action="store_true",
                               help="publish /clock at the bag's time (for use_sim_time)")
    replay_parser.add_argument("--remap", type=_remap, nargs="+", default=[],
                               metavar="FROM:=TO", help="rename topics")
    replay_parser.add_argument("--domain-id", type=_domain_id, metavar="N",
                               help="ROS_DOMAIN_ID (default: the environment's, else 0)")
    reproduce_parser = commands.add_parser(
        "reproduce", help="the paper reproduced: DOCS/reproduction.md and its figures")
    reproduce_parser.add_argument("--out", type=Path, default=Path("docs"), metavar="DOCS",
                                  help="documentation directory (default: docs)")
    commands.add_parser("scenarios", help="list the shipped scenarios")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fwds`` console script."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "sim":
            return sim(args.scenario, args.out, args.controller, args.overwrite)
        if args.command == "run":
            return run_command(args.scenario, args.out, args.mode, args.domain_id,
                               args.controller, args.overwrite)
        if args.command == "report":
            return report(args.bag, args.out, args.label)
        if args.command == "info":
            return info(args.bag)
        if args.command == "recontrol":
            return recontrol(args.bag, args.follower, args.out, args.controller,
                             tuple(args.gain), args.reference, args.domain_id, args.overwrite)
        if args.command == "replay":
            return replay(args.bag, ReplayOptions(
                args.rate, args.loop, tuple(args.topics), tuple(args.exclude),
                args.start_offset, args.clock, tuple(args.remap)), args.domain_id)
        if args.command == "reproduce":
            return reproduce(args.out)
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
