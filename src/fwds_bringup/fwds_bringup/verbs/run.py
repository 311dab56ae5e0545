"""``fwds run SCENARIO --out DIR``: the scenario over DDS, one process per node, recorded and
analysed."""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import (
    RUN_MODES,
    add_no_figures,
    controller_choices,
    domain_id,
    load,
    run_exit_code,
)

HELP = "one process per node over DDS, recorded"
HOST_LAYOUTS = ("one", "per-robot")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario file or shipped name")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--mode", choices=RUN_MODES, default=RUN_MODES[0],
                        help="lockstep: sim time, deterministic (default); realtime: "
                             "wall-clock rates")
    parser.add_argument("--domain-id", type=domain_id, metavar="N",
                        help="ROS_DOMAIN_ID of the run (default: a free one)")
    parser.add_argument("--controller", choices=controller_choices(),
                        help="run every follower on this controller, default gains")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing run in --out")
    parser.add_argument("--hosts", choices=HOST_LAYOUTS, default=HOST_LAYOUTS[0],
                        help="one: every node on this host, DDS on loopback (default); "
                             "per-robot: each robot on a network host of its own (network "
                             "namespaces joined by a bridge; needs root)")
    add_no_figures(parser)


def main(args: argparse.Namespace) -> int:
    # Here, not at the top: only the DDS verbs need rclpy (and its libraries) loaded.
    from fwds_bringup.dds.orchestrator import run
    from fwds_sim.wire.contract import RunMode

    scenario = load(args.scenario, args.controller)
    result = run(scenario, args.out, RunMode(args.mode), args.domain_id,
                 overwrite=args.overwrite, figures=args.figures,
                 hosts=args.hosts == "per-robot")
    return run_exit_code(result.status, result.signal)
