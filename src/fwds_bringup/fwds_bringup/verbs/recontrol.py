"""``fwds recontrol BAG --follower NAME --out DIR``: a bag's recorded inputs into a fresh
controller (open loop), its commands compared with the recorded ones.

From a ``fwds sim`` or lockstep ``fwds run`` bag, one new controller for that follower runs
with the parameters ``fwds run`` gives it (``--controller`` another law at its defaults,
``--gain`` and ``--reference`` changing it further), driven in lockstep with the recorded
leader posture, odometry and joint states. Open loop: the follower's states are the recorded
ones, so the new commands do not move it. ``DIR/bag`` holds the inputs, the new commands and
the statuses; ``DIR/comparison.json`` per command joint the max and RMS of new minus recorded,
and both controllers' saturation time and frame switches. With the recorded controller it
reproduces the recorded commands. A bag without a scenario, a realtime bag, an unknown follower
or a bad gain exits 2; a controller that dies or does not answer a step in 10 s exits 1.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import (
    REFERENCES,
    controller_choices,
    domain_id,
    pair,
    run_exit_code,
)

HELP = "a bag's inputs into a fresh controller, its commands compared"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Drive one new follower controller in lockstep with a bag's recorded leader posture "
        "and follower states, record its commands and compare them with the recorded ones. "
        "Open loop: the follower's states are the recorded ones, the new commands do not move "
        "it.")
    parser.add_argument("bag", type=Path, help="bag of fwds sim or a lockstep fwds run")
    parser.add_argument("--follower", required=True, metavar="NAME",
                        help="the follower whose controller is replaced")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--controller", choices=controller_choices(),
                        help="this law at its default gains and reference (default: the "
                             "recorded law, gains and reference)")
    parser.add_argument("--gain", type=pair("=", "NAME=VALUE"), nargs="+", default=[],
                        metavar="NAME=VALUE", help="gains of the law to change")
    parser.add_argument("--reference", choices=REFERENCES,
                        help="reference the law tracks")
    parser.add_argument("--domain-id", type=domain_id, metavar="N",
                        help="ROS_DOMAIN_ID (default: a free one)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier recontrol's bag in --out")


def main(args: argparse.Namespace) -> int:
    # The plan reads and checks the bag before dds.recontrol (which loads rclpy) is imported.
    from fwds_bringup.analysis.recontrol import plan
    from fwds_kinematics.controllers import ControllerName
    from fwds_kinematics.reference import ReferenceKind

    checked = plan(args.bag, args.follower,
                   None if args.controller is None else ControllerName(args.controller),
                   tuple(args.gain),
                   None if args.reference is None else ReferenceKind(args.reference))
    from fwds_bringup.dds.recontrol import recontrol

    result = recontrol(checked, args.out, args.domain_id, overwrite=args.overwrite)
    return run_exit_code(result.status, result.signal)
