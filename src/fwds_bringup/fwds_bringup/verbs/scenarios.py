"""``fwds scenarios``: the shipped scenarios, each with the first sentence of its description."""

from __future__ import annotations

import argparse
import re
import shutil

from fwds_bringup.verbs.common import EXIT_OK

HELP = "list the shipped scenarios"

_WIDTH = 100
"""The line width when the output is no terminal (and COLUMNS is unset)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``fwds scenarios`` takes no arguments."""


def summary(description: str, width: int) -> str:
    """The first sentence of ``description`` on one line, cut at a word to ``width``
    characters (marked with "...") if it is longer."""
    text = " ".join(description.split())
    sentence = re.split(r"(?<=[.!?])\s", text, maxsplit=1)[0]
    if len(sentence) <= width:
        return sentence
    return sentence[:width - 3].rsplit(" ", 1)[0].rstrip(",;:") + "..."


def main(args: argparse.Namespace) -> int:
    from fwds_bringup.scenario.scenario import load_scenario
    from fwds_bringup.scenario.shipped import resolve, shipped_names

    names = shipped_names()
    name_width = max(map(len, names), default=0)
    # At least 20 characters of description, however narrow the terminal.
    room = max(shutil.get_terminal_size((_WIDTH, 24)).columns - name_width - 2, 20)
    for name in names:
        line = f"{name:<{name_width}}  {summary(load_scenario(resolve(name)).description, room)}"
        print(line.rstrip())
    return EXIT_OK
