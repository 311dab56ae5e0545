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
from fwds_kinematics.errors import ConfigError

HELP = "one process per node over DDS, recorded"
HOST_LAYOUTS = ("one", "per-robot")
DISCOVERY = ("simple", "server")
REALTIME_INPUTS = ("reliable", "best_effort")
"""The values of :class:`fwds_sim.wire.qos.RealtimeInputs` (not imported for ``--help``)."""
"""The values of :class:`fwds_bringup.launch.hosts.Discovery` (not imported for ``--help``)."""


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
    parser.add_argument("--discovery", choices=DISCOVERY, default=DISCOVERY[0],
                        help="with --hosts per-robot: simple (unicast to every host, the "
                             "default) or server (a Fast DDS discovery server on the base "
                             "station)")
    parser.add_argument("--realtime-inputs", choices=REALTIME_INPUTS, default=None,
                        help="realtime: how the nodes and the recorder read the data topics: "
                             "reliable (every sample, repaired) or best_effort (what arrives); "
                             "default: README, \"QoS under loss\"")
    parser.add_argument("--link-loss", action="append", default=[], metavar="[ROBOT=]P",
                        help="with --hosts per-robot: drop each packet in or out of a "
                             "robot's host with probability P (every robot's, or ROBOT's); "
                             "repeatable")
    parser.add_argument("--link-rate", action="append", default=[], metavar="[ROBOT=]RATE",
                        help="with --hosts per-robot: cap what a robot's host sends, e.g. "
                             "500kbit or 2mbit; repeatable")
    parser.add_argument("--link-outage", action="append", default=[],
                        metavar="[ROBOT=]START:END",
                        help="with --hosts per-robot: drop every packet of a robot's host "
                             "from START to END s after the run's start; repeatable")
    parser.add_argument("--dry-run", action="store_true",
                        help="write the params files (and, with --hosts per-robot, the host "
                             "profiles) into --out and print what would run where, with which "
                             "environment; start nothing")
    add_no_figures(parser)


def main(args: argparse.Namespace) -> int:
    # Here, not at the top: only the DDS verbs need rclpy (and its libraries) loaded.
    from fwds_bringup.dds.orchestrator import dry_run, run
    from fwds_bringup.launch.graph import robot_names
    from fwds_bringup.launch.hosts import Discovery, PacketFaults
    from fwds_bringup.launch.params import DEFAULT_INPUTS
    from fwds_sim.wire.contract import RunMode
    from fwds_sim.wire.qos import RealtimeInputs

    scenario = load(args.scenario, args.controller)
    hosts = args.hosts == "per-robot"
    for option, value, default in (("--discovery", args.discovery, DISCOVERY[0]),
                                   ("--link-loss", args.link_loss, []),
                                   ("--link-rate", args.link_rate, []),
                                   ("--link-outage", args.link_outage, [])):
        if not hosts and value != default:
            raise ConfigError(option, option, "only with --hosts per-robot (one host has no "
                              "network links)", value)
    faults = PacketFaults.parse(args.link_loss, args.link_rate, robot_names(scenario),
                                args.link_outage)
    inputs = DEFAULT_INPUTS if args.realtime_inputs is None else RealtimeInputs(
        args.realtime_inputs)
    if args.dry_run:
        print(dry_run(scenario, args.out, RunMode(args.mode), args.domain_id,
                      overwrite=args.overwrite, hosts=hosts,
                      discovery=Discovery(args.discovery), inputs=inputs))
        return 0
    result = run(scenario, args.out, RunMode(args.mode), args.domain_id,
                 overwrite=args.overwrite, figures=args.figures, hosts=hosts,
                 discovery=Discovery(args.discovery), faults=faults, inputs=inputs)
    return run_exit_code(result.status, result.signal)
