"""``fwds base-station SCENARIO --out DIR``: the base station of a run whose nodes were started
elsewhere (docs/deploy.md): record, open the start gate, analyse; start no node.

For nodes started by hand from a dry run's plan (``fwds run --dry-run``): it records, opens the
start gate once every node of the scenario is ready (in lockstep it keeps ``/clock``), and
writes ``metrics.json``. On loopback unless given the station's Fast DDS profile, which must
name no address outside ``--network`` (a private network).
"""

from __future__ import annotations

import argparse
import ipaddress
from pathlib import Path
from typing import TYPE_CHECKING

from fwds_bringup.verbs.common import (
    REALTIME_RULES,
    RUN_MODES,
    add_no_figures,
    add_realtime_qos,
    domain_id,
    load,
    realtime_qos,
    refuse_inapplicable,
    run_exit_code,
)
from fwds_kinematics.errors import ConfigError

if TYPE_CHECKING:
    from fwds_bringup.launch.options import RunOptions

HELP = "record a run whose nodes were started elsewhere; open its gate"
SMALLEST_PREFIX = 16
"""The widest robots' network ``--network`` takes (a /16: 65,534 addresses)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="the scenario the nodes' params files were made from")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--mode", choices=RUN_MODES, default=RUN_MODES[1],
                        help="as the nodes' params files say: realtime (for robots on their "
                             f"own machines) or lockstep (default: {RUN_MODES[1]})")
    parser.add_argument("--domain-id", type=domain_id, metavar="N", required=True,
                        help="ROS_DOMAIN_ID of the run (the nodes' environment has the same)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an existing run in --out")
    parser.add_argument("--profile", type=Path, metavar="FILE",
                        help="this station's Fast DDS profile (from `fwds run --dry-run "
                             "--hosts per-robot`, its addresses made the machines' own); "
                             "default: loopback, for nodes on this machine")
    parser.add_argument("--network", metavar="CIDR",
                        help="with --profile: the robots' private network; the profile may "
                             "name no address outside it")
    add_realtime_qos(parser)
    add_no_figures(parser)


def _network(profile: Path | None, network: str | None
             ) -> tuple[Path, frozenset[str]] | None:
    if (profile is None) != (network is None):
        raise ConfigError("--network", "--profile and --network", "both or neither",
                          network if profile is None else None)
    if profile is None or network is None:
        return None
    try:
        subnet = ipaddress.ip_network(network, strict=False)
    except ValueError:
        subnet = None
    if subnet is None or not subnet.is_private or subnet.prefixlen < SMALLEST_PREFIX:
        raise ConfigError("--network", "--network", "a private IPv4 network of at most a "
                          f"/{SMALLEST_PREFIX}, e.g. 10.0.7.0/24", network)
    return profile, frozenset(str(address) for address in subnet.hosts())


def run_options(args: argparse.Namespace) -> RunOptions:
    """The run the arguments describe (what ``fwds run --dry-run`` told them from:
    :func:`fwds_bringup.launch.options.base_station_command`)."""
    from fwds_bringup.launch.options import RunOptions
    from fwds_sim.wire.contract import RunMode

    refuse_inapplicable(args, REALTIME_RULES)
    return RunOptions(args.out, RunMode(args.mode), args.domain_id, overwrite=args.overwrite,
                      figures=args.figures, realtime=realtime_qos(args))


def main(args: argparse.Namespace) -> int:
    from fwds_bringup.dds.orchestrator import base_station

    options = run_options(args)
    scenario = load(args.scenario, None)
    result = base_station(scenario, options, _network(args.profile, args.network))
    return run_exit_code(result.status, result.signal)
