"""``fwds replay BAG``: re-publish a bag over loopback DDS with its original timing.

Each message's raw CDR bytes on its topic, of the type the bag names, at its log time from the
bag's start plus ``--start-offset``, scaled by ``1 / --rate``; each topic's publisher offers the
QoS recorded for it. ``--topics`` and ``--exclude`` choose topics by their names in the bag,
``--remap FROM:=TO`` renames them, ``--loop`` repeats until Ctrl-C, ``--clock`` publishes
``/clock`` at the bag's time (for nodes with ``use_sim_time``). It waits up to 5 s for a
subscriber to show and for its publishers to match, so a waiting recorder misses nothing; on a
terminal, space pauses and resumes. The environment is checked confined to loopback as for
``fwds run``. Ctrl-C stops it (exit 0); a bad bag or a topic the bag lacks exits 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import EXIT_OK, domain_id, non_negative, pair, positive

HELP = "re-publish a bag over loopback DDS"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    parser.add_argument("--rate", type=positive, default=1.0, metavar="R",
                        help="speed factor (default: 1)")
    parser.add_argument("--loop", action="store_true", help="repeat until Ctrl-C")
    parser.add_argument("--topics", nargs="+", default=[], metavar="T",
                        help="only these topics")
    parser.add_argument("--exclude", nargs="+", default=[], metavar="T",
                        help="not these topics")
    parser.add_argument("--start-offset", type=non_negative, default=0.0, metavar="S",
                        help="skip the bag's first S seconds")
    parser.add_argument("--clock", action="store_true",
                        help="publish /clock at the bag's time (for use_sim_time)")
    parser.add_argument("--remap", type=pair(":=", "FROM:=TO"), nargs="+", default=[],
                        metavar="FROM:=TO", help="rename topics")
    parser.add_argument("--domain-id", type=domain_id, metavar="N",
                        help="ROS_DOMAIN_ID (default: the environment's, else 0)")


def main(args: argparse.Namespace) -> int:
    from fwds_bringup.bag.reader import read_bag
    from fwds_bringup.bag.schedule import ReplayOptions, plan_replay

    options = ReplayOptions(args.rate, args.loop, tuple(args.topics), tuple(args.exclude),
                            args.start_offset, args.clock, tuple(args.remap))
    plan = plan_replay(read_bag(args.bag), options)
    # Only once the bag is read: a bad bag is refused without loading rclpy.
    from fwds_bringup.dds import player
    from fwds_bringup.dds.env import given_domain

    domain = given_domain(args.domain_id)
    print(f"fwds replay: {len(plan.messages)} messages on {len(plan.topics)} topics, "
          f"{plan.period:.3f} s a pass, domain {domain}", flush=True)
    result = player.play(plan, options.loop, domain)
    print(f"fwds replay: published {result.published} messages", flush=True)
    return EXIT_OK
