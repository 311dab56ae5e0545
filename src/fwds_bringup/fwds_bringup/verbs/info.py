"""``fwds info BAG``: topics, types, counts, duration, start and end, storage of a bag.

Like ``ros2 bag info``: files, size, storage, duration, start and end, message count, and each
topic's type and count, and the publishers a run did not start. ``BAG`` is a rosbag2 directory
or a bare ``.mcap`` file from any ROS 2 tool; a directory is summarised from its
``metadata.yaml`` once each MCAP file's summary is found (a file without one was cut short and
is read record by record, and said to be truncated). It loads neither numpy nor rclpy. A
missing or damaged bag exits 2 naming it.
"""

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
