"""docs/cli.md is what the parser and the verbs' docstrings make (``make cli-doc``), with a
section for every verb and action, every option of each in it."""

from __future__ import annotations

import re
from pathlib import Path

from fwds_bringup.cli import VERBS
from fwds_bringup.cli_reference import markdown, verb_help

PAGE = Path(__file__).resolve().parents[2] / "docs" / "cli.md"


def test_the_checked_in_page_is_what_the_parser_makes() -> None:
    assert PAGE.read_text(encoding="utf-8") == markdown(), "docs/cli.md is stale: make cli-doc"


def test_every_verb_has_its_section_with_each_of_its_options() -> None:
    page = markdown()
    for name in VERBS:
        section = page.split(f"\n## fwds {name}\n", 1)[1].split("\n## ", 1)[0]
        options = set(re.findall(r"(?<![\w-])--[a-z][a-z-]+", verb_help(name)))
        assert options and all(option in section for option in options), name


def test_the_help_is_that_of_the_verb_not_of_the_whole_command() -> None:
    assert verb_help("sim").startswith("usage: fwds sim ")
    assert verb_help("scenario", "new").startswith("usage: fwds scenario new ")
