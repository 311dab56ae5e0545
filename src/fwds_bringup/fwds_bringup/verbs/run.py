"""``fwds run SCENARIO --out DIR``: the scenario over DDS, one process per node, recorded and
analysed."""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import (
    ENGINES,
    RUN_MODES,
    add_no_figures,
    add_realtime_qos,
    controller_choices,
    domain_id,
    load,
    realtime_qos,
    run_exit_code,
)
from fwds_kinematics.errors import ConfigError

HELP = "the nodes as OS processes over DDS, recorded"
HOST_LAYOUTS = ("one", "per-robot")
DISCOVERY = ("simple", "server")
"""The values of :class:`fwds_bringup.launch.hosts.Discovery` (not imported for ``--help``)."""
LAYOUTS = ("per-node", "per-robot", "single")
"""The values of :class:`fwds_bringup.launch.layout.Layout` (not imported for ``--help``)."""
AUTO = "auto"
"""``--layout``'s default: :func:`fwds_bringup.launch.layout.fastest` for the run."""
MAX_HEARTBEAT = 60.0
"""The longest heartbeat period taken (s): past it a lost start gate would outlast the run."""


def _heartbeat(text: str | None, default: float) -> float:
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value <= MAX_HEARTBEAT:
        raise ConfigError("--heartbeat-period", "--heartbeat-period",
                          f"seconds in (0, {MAX_HEARTBEAT:g}]", text)
    return value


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
    add_realtime_qos(parser)
    parser.add_argument("--layout", default=AUTO, metavar="|".join((AUTO, *LAYOUTS)) + "|FILE",
                        help="which nodes share an OS process: auto (default: the fastest "
                             "measured for the mode and the number of followers, README "
                             "\"Scale\"; per-node with --hosts per-robot), per-node, per-robot "
                             "(a robot's nodes together), single (all in one), or a layout "
                             "file (docs/dds_stack.md, \"Layouts\"); one host only")
    parser.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                        help="the cars' and controllers' step functions: numba (the "
                             "compiled kernels fwds sim runs; each process loads them once) "
                             f"or numpy (the reference); default {ENGINES[0]}")
    parser.add_argument("--heartbeat-period", default=None, metavar="S",
                        help="with --hosts per-robot: how often (s) a reliable writer "
                             "heartbeats (Fast DDS repairs a lost sample after one); "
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
    from fwds_bringup.launch.hosts import HEARTBEAT_PERIOD, Discovery, PacketFaults
    from fwds_bringup.launch.layout import Layout, fastest
    from fwds_kinematics.compiled.engine import Engine
    from fwds_sim.wire.contract import RunMode

    scenario = load(args.scenario, args.controller)
    hosts = args.hosts == "per-robot"
    for option, value, default in (("--discovery", args.discovery, DISCOVERY[0]),
                                   ("--link-loss", args.link_loss, []),
                                   ("--link-rate", args.link_rate, []),
                                   ("--link-outage", args.link_outage, []),
                                   ("--heartbeat-period", args.heartbeat_period, None)):
        if not hosts and value != default:
            raise ConfigError(option, option, "only with --hosts per-robot (one host has no "
                              "network links)", value)
    faults = PacketFaults.parse(args.link_loss, args.link_rate, robot_names(scenario),
                                args.link_outage)
    if hosts and args.layout not in (AUTO, Layout.PER_NODE.value):
        raise ConfigError("--layout", "--layout", "auto or per-node with --hosts per-robot (a "
                          "process is on one host)", args.layout)
    mode = RunMode(args.mode)
    layout = (Layout.PER_NODE if hosts else fastest(mode, len(scenario.formation.followers))
              if args.layout == AUTO else
              Layout(args.layout) if args.layout in LAYOUTS else Path(args.layout))
    realtime = realtime_qos(args)
    heartbeat = _heartbeat(args.heartbeat_period, HEARTBEAT_PERIOD)
    if args.dry_run:
        print(dry_run(scenario, args.out, mode, args.domain_id,
                      overwrite=args.overwrite, hosts=hosts, discovery=Discovery(args.discovery),
                      realtime=realtime, heartbeat=heartbeat, engine=Engine(args.engine)))
        return 0
    result = run(scenario, args.out, mode, args.domain_id,
                 overwrite=args.overwrite, figures=args.figures, hosts=hosts,
                 discovery=Discovery(args.discovery), faults=faults, realtime=realtime,
                 heartbeat=heartbeat, layout=layout, engine=Engine(args.engine))
    return run_exit_code(result.status, result.signal)
