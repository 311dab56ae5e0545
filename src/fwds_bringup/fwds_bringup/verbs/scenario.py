"""``fwds scenario list|show|new``: the shipped scenarios, one scenario's file, and a new
scenario of a formation of many followers.

``list`` prints each shipped scenario with the first sentence of its description; ``show
SCENARIO`` prints a scenario's YAML (a shipped name or a path, validated), to copy and edit;
``new --followers N --shape SHAPE --out FILE`` writes N FWDS followers in one of the shapes of
:mod:`fwds_kinematics.shapes` (a line abreast, a column, a V, a triangle, a diamond, a ring or a
grid), every two slots and every slot and the leader at least ``--spacing`` m apart (at least 3
wheelbases, the default), each
starting within a tenth of the spacing of its slot (seeded by ``--seed``), the leader at 1 m/s
on a circle wide enough for the formation, a figure eight or a straight line
(:mod:`fwds_bringup.scenario.generate`).

In a scenario file, each follower ``follows:`` the leader or another follower (a chain; a
cycle is refused), ``shape: {kind, spacing}`` places the followers instead of a ``slot:``
each, and ``events:`` changes the formation at times ``t``: ``slot``, ``shape``, ``follows``,
``gains``, ``controller`` or ``leader_profile`` (docs/scenarios.md, "Shapes, events and live
slots"). Over DDS those changes are the controllers' parameters, which ``fwds param set`` also
sets."""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

from fwds_bringup.verbs.common import EXIT_OK
from fwds_kinematics.errors import ConfigError

HELP = "list the shipped scenarios, show one, or write a new one"
SHAPES = ("line", "column", "v", "triangle", "diamond", "ring", "grid")
"""The values of :class:`fwds_kinematics.shapes.Shape` (tested equal): named here so that
``--help`` imports no numpy."""
PROFILES = ("circle", "eight", "straight")
"""The values of :class:`fwds_bringup.scenario.generate.Profile` (tested equal)."""
DEFAULT_SPACING = 1.5
"""``--spacing``'s default (m): 3 wheelbases of the generated cars (tested equal to
``generate.SPACING_IN_WHEELBASES * generate.WHEELBASE``), the least the generator allows."""

_WIDTH = 100
"""The line width when the output is no terminal (and COLUMNS is unset)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", required=True, metavar="{list,show,new}")
    actions.add_parser("list", help="the shipped scenarios, each with its first sentence")
    show = actions.add_parser("show", help="print a scenario's YAML (validated)")
    show.add_argument("scenario", help="scenario file or shipped name")
    new = actions.add_parser("new", help="write a scenario of N followers in a shape")
    new.add_argument("--followers", type=int, required=True, metavar="N")
    new.add_argument("--shape", choices=SHAPES, required=True)
    new.add_argument("--spacing", type=float, default=DEFAULT_SPACING, metavar="M",
                     help="least distance (m) between two slots, and a slot and the leader "
                          f"(default: {DEFAULT_SPACING:g})")
    new.add_argument("--profile", choices=PROFILES, default=PROFILES[0],
                     help=f"the leader's path (default: {PROFILES[0]})")
    new.add_argument("--seed", type=int, default=0, help="scatters the start (default: 0)")
    new.add_argument("--out", type=Path, required=True, help="the scenario file to write")
    new.add_argument("--overwrite", action="store_true", help="replace an existing file")


def main(args: argparse.Namespace) -> int:
    return {"list": list_shipped, "show": show, "new": new}[args.action](args)


def summary(description: str, width: int) -> str:
    """The first sentence of ``description`` on one line, cut at a word to ``width``
    characters (marked with "...") if it is longer."""
    text = " ".join(description.split())
    sentence = re.split(r"(?<=[.!?])\s", text, maxsplit=1)[0]
    if len(sentence) <= width:
        return sentence
    return sentence[:width - 3].rsplit(" ", 1)[0].rstrip(",;:") + "..."


def list_shipped(_: argparse.Namespace) -> int:
    import yaml

    from fwds_bringup.scenario.shipped import resolve, shipped_names

    names = shipped_names()
    name_width = max(map(len, names), default=0)
    # At least 20 characters of description, however narrow the terminal.
    room = max(shutil.get_terminal_size((_WIDTH, 24)).columns - name_width - 2, 20)
    for name in names:
        # The description alone (the tests validate every shipped scenario whole).
        description = yaml.safe_load(resolve(name).read_text(encoding="utf-8"))["description"]
        print(f"{name:<{name_width}}  {summary(description, room)}".rstrip())
    return EXIT_OK


def show(args: argparse.Namespace) -> int:
    from fwds_bringup.scenario.scenario import load_scenario
    from fwds_bringup.scenario.shipped import resolve

    print(load_scenario(resolve(args.scenario)).text, end="")
    return EXIT_OK


def new(args: argparse.Namespace) -> int:
    from fwds_bringup.scenario.generate import Profile, new_scenario
    from fwds_bringup.scenario.scenario import parse_scenario
    from fwds_kinematics.shapes import Shape

    if args.out.exists() and not args.overwrite:
        raise ConfigError(str(args.out), "--out", "a file that does not exist yet (or "
                          "--overwrite)", str(args.out))
    text = new_scenario(args.followers, Shape(args.shape), args.spacing,
                        Profile(args.profile), args.seed)
    parse_scenario(text, str(args.out))  # what it writes is a valid scenario
    args.out.write_text(text, encoding="utf-8")
    print(f"{args.out}: {args.followers} followers, {args.shape}, {args.spacing:g} m apart, "
          f"leader on a {args.profile} path")
    return EXIT_OK
