"""``fwds info BAG``: topics, types, counts, duration, start and end, storage of a bag."""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import EXIT_OK

HELP = "what a bag holds (like ros2 bag info)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")


def main(args: argparse.Namespace) -> int:
    from fwds_bringup.bag.info import bag_info

    print(bag_info(args.bag).text())
    return EXIT_OK
