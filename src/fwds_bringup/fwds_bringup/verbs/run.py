"""``fwds run SCENARIO --out DIR``: the scenario over DDS, one OS process per node, recorded and
analysed.

The cars, the leader's driver and each follower's controller (and a link node on each impaired
link) start behind a start gate, in processes as ``--layout`` says; the orchestrator records
every topic into ``DIR/bag`` and analyses the bag as ``fwds sim`` does (docs/dds_stack.md).
``DIR`` also gets ``params/<node>.yaml`` (each node's ROS parameters: run a node by hand with
``./fwds-env python -m fwds_sim.car_node --ros-args --params-file DIR/params/car_leader.yaml
-r __node:=car_leader``) and ``logs/<node>.log``.

- ``--mode lockstep`` (the default): sim time on ``/clock``, one step after the other as fast
  as the messages go; deterministic, and the trajectories equal ``fwds sim``'s to 1e-9 m.
- ``--mode realtime``: wall-clock timers at the scenario's ``realtime`` rates for
  ``timing.duration`` seconds; ``metrics.json`` adds ``latency`` (each command's receive time
  at the recorder minus its stamp, the state time it answers: p50, p99, max) and
  ``missed_deadlines`` (commands later than one controller period).
- Every process is confined to loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the
  shipped Fast DDS profile); an environment that would let DDS leave the machine (a
  ``ROS_STATIC_PEERS``, a ``ROS_DISCOVERY_SERVER``, another RMW, a missing or open profile) is
  refused with exit code 2 before anything starts.
- ``--hosts per-robot`` (as root): each robot on a network host of its own (network namespaces
  joined by a bridge, a private /24 with no route out, removed when the run ends), DDS over UDP
  between them; packet faults by the kernel on a robot's host (``--link-loss``,
  ``--link-rate``, ``--link-outage``); ``--dry-run`` writes the params files and host profiles
  and prints what would run where (docs/deploy.md runs it on real machines).
- ``--live`` serves the run to Foxglove over its WebSocket protocol as it is recorded
  (``--live-host``, default 127.0.0.1, and only that across hosts; ``--live-port``, default
  8765): every topic with its ROS 2 message definition, each message's CDR bytes as the
  recorder gets them, the server's time the run's sim time in lockstep (docs/foxglove.md).
- A node that dies fails the run (exit 1) naming it, with its log's last lines; Ctrl-C or
  SIGTERM stops it (exit 130 or 143). Either way the bag is closed and readable.

An option that does not apply to the chosen mode or hosts exits 2 naming it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import (
    ENGINES,
    REALTIME_RULES,
    RUN_MODES,
    Applies,
    add_no_figures,
    add_realtime_qos,
    add_repeatable,
    controller_choices,
    domain_id,
    load,
    realtime_qos,
    refuse_inapplicable,
    run_exit_code,
    value,
)
from fwds_bringup.verbs.view import LIVE_RULES, add_live, live_address
from fwds_kinematics.errors import ConfigError

HELP = "the nodes as OS processes over DDS, recorded"
HOST_LAYOUTS = ("one", "per-robot")
DISCOVERY = ("simple", "server")
"""The values of :class:`fwds_bringup.launch.hosts.Discovery` (not imported for ``--help``)."""
LAYOUTS = ("per-node", "per-robot", "single")
"""The values of :class:`fwds_bringup.launch.layout.Layout` (not imported for ``--help``)."""
AUTO = "auto"
"""``--layout``'s default: :func:`fwds_bringup.launch.layout.fastest` for the run."""
HEARTBEAT_PERIOD = 0.1
"""``fwds_bringup.launch.hosts.HEARTBEAT_PERIOD`` (tested equal), for ``--help``."""
MAX_HEARTBEAT = 60.0
"""The longest heartbeat period taken (s): past it a lost start gate would outlast the run."""

ACROSS_HOSTS = Applies("--hosts per-robot", lambda args: args.hosts == "per-robot")
ON_ONE_HOST = Applies("--hosts one (a process is on one host)",
                      lambda args: args.hosts == "one")
STARTED_HERE = Applies("a run started here (not --dry-run)", lambda args: not args.dry_run)
RULES = {**REALTIME_RULES, "--discovery": ACROSS_HOSTS, "--heartbeat-period": ACROSS_HOSTS,
         "--link-loss": ACROSS_HOSTS, "--link-rate": ACROSS_HOSTS,
         "--link-outage": ACROSS_HOSTS, "--layout": ON_ONE_HOST, "--live": STARTED_HERE,
         **LIVE_RULES}
"""Which options apply when; any other is refused (exit 2) when given."""


def _heartbeat(text: str) -> float:
    try:
        period = float(text)
    except ValueError:
        period = float("nan")
    if not 0.0 < period <= MAX_HEARTBEAT:
        raise ConfigError("--heartbeat-period", "--heartbeat-period",
                          f"seconds in (0, {MAX_HEARTBEAT:g}]", text)
    return period


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario file or shipped name")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing run in --out")
    parser.add_argument("--controller", choices=controller_choices(),
                        help="run every follower on this controller, default gains")
    add_no_figures(parser)
    parser.add_argument("--dry-run", action="store_true",
                        help="write the params files (and, across hosts, the host profiles) "
                             "into --out and print what would run where, with which "
                             "environment; start nothing")
    dds = parser.add_argument_group("the run")
    dds.add_argument("--mode", choices=RUN_MODES, default=RUN_MODES[0],
                     help="lockstep: sim time, deterministic; realtime: wall-clock rates "
                          f"(default: {RUN_MODES[0]})")
    dds.add_argument("--domain-id", type=domain_id, metavar="N",
                     help="ROS_DOMAIN_ID of the run (default: a free one)")
    dds.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                     help="the cars' and controllers' step functions: numba (the compiled "
                          "kernels fwds sim runs) or numpy (the reference) "
                          f"(default: {ENGINES[0]})")
    dds.add_argument("--hosts", choices=HOST_LAYOUTS, default=HOST_LAYOUTS[0],
                     help="one: every node on this host, DDS on loopback; per-robot: each "
                          "robot on a network host of its own (needs root) "
                          f"(default: {HOST_LAYOUTS[0]})")
    one = parser.add_argument_group("on one host (--hosts one)")
    one.add_argument("--layout", default=argparse.SUPPRESS,
                     metavar="|".join((AUTO, *LAYOUTS)) + "|FILE",
                     help="which nodes share an OS process: the fastest measured for the mode "
                          "and the number of followers (auto), one each (per-node), a "
                          "robot's together (per-robot), all in one (single), or a layout "
                          f"file (docs/dds_stack.md, \"Layouts\") (default: {AUTO})")
    realtime = parser.add_argument_group("in realtime (--mode realtime)")
    add_realtime_qos(realtime)
    hosts = parser.add_argument_group("across hosts (--hosts per-robot)")
    hosts.add_argument("--discovery", choices=DISCOVERY, default=argparse.SUPPRESS,
                       help="simple (unicast to every host) or server (a Fast DDS discovery "
                            f"server on the base station) (default: {DISCOVERY[0]})")
    hosts.add_argument("--heartbeat-period", default=argparse.SUPPRESS, metavar="S",
                       help="how often (s) a reliable writer heartbeats: Fast DDS repairs a "
                            f"lost sample after one (default: {HEARTBEAT_PERIOD:g})")
    add_repeatable(hosts, "--link-loss", default=argparse.SUPPRESS, metavar="[ROBOT=]P",
                   help="drop each packet in or out of a robot's host with probability P "
                        "(every robot's, or ROBOT's)")
    add_repeatable(hosts, "--link-rate", default=argparse.SUPPRESS, metavar="[ROBOT=]RATE",
                   help="cap what a robot's host sends, e.g. 500kbit or 2mbit")
    add_repeatable(hosts, "--link-outage", default=argparse.SUPPRESS,
                   metavar="[ROBOT=]START:END",
                   help="drop every packet of a robot's host from START to END s after the "
                        "start")
    add_live(parser, "serve the run to Foxglove over WebSocket as it is recorded")


def main(args: argparse.Namespace) -> int:
    # Here, not at the top: only the DDS verbs need rclpy (and its libraries) loaded.
    from fwds_bringup.dds.orchestrator import dry_run, run
    from fwds_bringup.launch.graph import robot_names
    from fwds_bringup.launch.hosts import Discovery, PacketFaults
    from fwds_bringup.launch.layout import Layout
    from fwds_bringup.launch.options import HostOptions, LiveOptions, RunOptions
    from fwds_kinematics.compiled.engine import Engine
    from fwds_sim.wire.contract import RunMode

    refuse_inapplicable(args, RULES)
    scenario = load(args.scenario, args.controller)
    hosts = None
    if args.hosts == "per-robot":
        hosts = HostOptions(
            Discovery(value(args, "--discovery", DISCOVERY[0])),
            PacketFaults.parse(value(args, "--link-loss", []), value(args, "--link-rate", []),
                               robot_names(scenario), value(args, "--link-outage", [])),
            _heartbeat(str(value(args, "--heartbeat-period", HEARTBEAT_PERIOD))))
    layout = value(args, "--layout", AUTO)
    options = RunOptions(
        args.out, RunMode(args.mode), args.domain_id, overwrite=args.overwrite,
        figures=args.figures, realtime=realtime_qos(args), hosts=hosts,
        layout=(None if layout == AUTO else Layout(layout) if layout in LAYOUTS
                else Path(layout)),
        engine=Engine(args.engine),
        live=None if (address := live_address(args)) is None else LiveOptions(*address))
    if args.dry_run:
        print(dry_run(scenario, options))
        return 0
    result = run(scenario, options)
    return run_exit_code(result.status, result.signal)
