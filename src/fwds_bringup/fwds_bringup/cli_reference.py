"""docs/cli.md: every verb and option of ``fwds``, written from the parser and the verbs'
docstrings, so that the page cannot drift from the command (a test compares it with what this
writes). ``python -m fwds_bringup.cli_reference docs/cli.md`` (``make cli-doc``) writes it."""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path

from fwds_bringup import cli

__all__ = ["markdown", "verb_help"]

WIDTH = 100
"""The help's line width on the page (argparse takes the terminal's from ``COLUMNS``)."""

_ROLE = re.compile(r":(?:mod|class|func|data|meth|attr):`~?([^`]+)`")


def _parsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The sub-parsers of ``parser``, by name."""
    for action in parser._actions:  # argparse exposes its sub-parsers only so
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def verb_help(*path: str) -> str:
    """``fwds VERB [ACTION] --help`` as the terminal shows it, ``WIDTH`` columns wide."""
    before = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(WIDTH)
    try:
        parser = cli.build_parser(path[:1])
        for name in path:
            parser = _parsers(parser)[name]
        return parser.format_help()
    finally:
        if before is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = before


def _prose(docstring: str | None) -> str:
    """A docstring as markdown: double backticks to single, Sphinx roles to their names."""
    text = (docstring or "").strip()
    return _ROLE.sub(lambda m: f"`{m.group(1)}`", text.replace("``", "`"))


def markdown() -> str:
    """The whole of docs/cli.md."""
    lines = ["# The `fwds` command", "",
             "<!-- Written by `make cli-doc` from the parser and the verbs' docstrings "
             "(src/fwds_bringup/fwds_bringup/verbs/): edit those, not this page. -->", "",
             cli.DESCRIPTION, "",
             "`./fwds` at the workspace's root runs the command in the workspace's environment "
             "(the venv, the colcon install, DDS confined to loopback); `./fwds-env CMD` runs "
             "any command in it.", "",
             "```", cli.EPILOG, "```", ""]
    if cli.RENAMED:
        old = ", ".join(f"`fwds {name}` (now `fwds {' '.join(new)}`)"
                        for name, new in cli.RENAMED.items())
        lines += [f"Old names kept for one release, each saying so when used: {old}.", ""]
    for name, verb in cli.VERBS.items():
        lines += [f"## fwds {name}", "", verb.HELP[0].upper() + verb.HELP[1:] + ".", "",
                  _prose(verb.__doc__), "",
                  "```", verb_help(name).rstrip(), "```", ""]
        for action in _parsers(_parsers(cli.build_parser([name]))[name]):
            lines += [f"### fwds {name} {action}", "", "```",
                      verb_help(name, action).rstrip(), "```", ""]
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Write the page to the path given."""
    if len(argv) != 1:
        print("usage: python -m fwds_bringup.cli_reference docs/cli.md", file=sys.stderr)
        return 2
    Path(argv[0]).write_text(markdown(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
