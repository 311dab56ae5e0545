"""``fwds replay BAG``: re-publish a bag over loopback DDS with its original timing, or with
``--live`` serve it to Foxglove instead (``fwds view``).

Each message's raw CDR bytes on its topic, of the type the bag names, at its log time from the
bag's start plus ``--start-offset``, scaled by ``1 / --rate``; each topic's publisher offers the
QoS recorded for it. ``--topics`` and ``--exclude`` choose topics by their names in the bag,
``--remap FROM:=TO`` renames them, ``--loop`` repeats until Ctrl-C, ``--clock`` publishes
``/clock`` at the bag's time (for nodes with ``use_sim_time``). It waits up to 5 s for a
subscriber to show and for its publishers to match, so a waiting recorder misses nothing; on a
terminal, space pauses and resumes. The environment is checked confined to loopback as for
``fwds run``. With ``--live`` (``--live-host``, ``--live-port``) the bag goes to Foxglove's
WebSocket protocol as ``fwds view`` serves it, and the DDS options are refused. Ctrl-C stops
it (exit 0); a bad bag or a topic the bag lacks exits 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import (
    EXIT_OK,
    Applies,
    add_repeatable,
    domain_id,
    non_negative,
    pair,
    positive,
    refuse_inapplicable,
    value,
)
from fwds_bringup.verbs.view import LIVE_RULES, add_live, live_address, serve

HELP = "re-publish a bag over loopback DDS (--live: to Foxglove)"
OVER_DDS = Applies("a replay over DDS (not --live)", lambda args: live_address(args) is None)
RULES = {"--loop": OVER_DDS, "--start-offset": OVER_DDS, "--clock": OVER_DDS,
         "--remap": OVER_DDS, "--domain-id": OVER_DDS, **LIVE_RULES}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    parser.add_argument("--rate", type=positive, default=1.0, metavar="R",
                        help="speed factor (default: 1)")
    add_repeatable(parser, "--topics", metavar="T", help="only these topics")
    add_repeatable(parser, "--exclude", metavar="T", help="not these topics")
    dds = parser.add_argument_group("over DDS")
    dds.add_argument("--loop", action="store_true", default=argparse.SUPPRESS,
                     help="repeat until Ctrl-C")
    dds.add_argument("--start-offset", type=non_negative, default=argparse.SUPPRESS,
                     metavar="S", help="skip the bag's first S seconds (default: 0)")
    dds.add_argument("--clock", action="store_true", default=argparse.SUPPRESS,
                     help="publish /clock at the bag's time (for use_sim_time)")
    add_repeatable(dds, "--remap", type=pair(":=", "FROM:=TO"), default=argparse.SUPPRESS,
                   metavar="FROM:=TO", help="rename topics")
    dds.add_argument("--domain-id", type=domain_id, default=argparse.SUPPRESS, metavar="N",
                     help="ROS_DOMAIN_ID (default: the environment's, else 0)")
    add_live(parser, "serve the bag to Foxglove over WebSocket instead (as fwds view)")


def main(args: argparse.Namespace) -> int:
    refuse_inapplicable(args, RULES)
    address = live_address(args)
    if address is not None:
        return serve(args.bag, *address, args.rate, False, args.topics, args.exclude)
    from fwds_bringup.bag.reader import read_bag
    from fwds_bringup.bag.schedule import ReplayOptions, plan_replay

    options = ReplayOptions(args.rate, value(args, "--loop", False), tuple(args.topics),
                            tuple(args.exclude), value(args, "--start-offset", 0.0),
                            value(args, "--clock", False), tuple(value(args, "--remap", [])))
    plan = plan_replay(read_bag(args.bag), options)
    # Only once the bag is read: a bad bag is refused without loading rclpy.
    from fwds_bringup.dds import player
    from fwds_bringup.dds.env import given_domain

    domain = given_domain(value(args, "--domain-id", None))
    print(f"fwds replay: {len(plan.messages)} messages on {len(plan.topics)} topics, "
          f"{plan.period:.3f} s a pass, domain {domain}", flush=True)
    result = player.play(plan, options.loop, domain)
    print(f"fwds replay: published {result.published} messages", flush=True)
    return EXIT_OK
