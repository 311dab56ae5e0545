"""Every verb that reads a bag refuses a damaged one the same way: exit code 2 and a message
naming the bag; replay and recontrol before any DDS starts (these tests are not marked dds, so
tests/conftest.py would fail them if one did), view before it serves."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from fwds_bringup.cli import EXIT_BAD_INPUT, main


def _garbage_mcap(folder: Path) -> Path:
    bag = folder / "x.mcap"
    bag.write_bytes(bytes(range(256)) * 8)
    return bag


def _broken_metadata(folder: Path) -> Path:
    bag = folder / "broken_bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n  : :\n")
    return bag


def _non_utf8_metadata(folder: Path) -> Path:
    bag = folder / "latin_bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_bytes(b"\xff\xfe\x00 not text")
    return bag


DAMAGED: dict[str, Callable[[Path], Path]] = {
    "garbage bytes in x.mcap": _garbage_mcap,
    "a directory whose metadata.yaml is no YAML": _broken_metadata,
    "a directory whose metadata.yaml is no UTF-8": _non_utf8_metadata,
}

VERBS: dict[str, Callable[[Path, Path], list[str]]] = {
    "info": lambda bag, _: ["info", str(bag)],
    "report": lambda bag, out: ["report", str(bag), "--out", str(out)],
    "replay": lambda bag, _: ["replay", str(bag)],
    "view": lambda bag, _: ["view", str(bag), "--port", "0"],
    "recontrol": lambda bag, out: ["recontrol", str(bag), "--follower", "follower1",
                                   "--out", str(out)],
}


CASES = [pytest.param(verb, damage, id=f"{verb}: {damage}")
         for verb in VERBS for damage in DAMAGED]


@pytest.mark.parametrize(("verb", "damage"), CASES)
def test_a_damaged_bag_makes_every_verb_that_reads_bags_exit_2_naming_it(
    verb: str, damage: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = DAMAGED[damage](tmp_path)
    assert main(VERBS[verb](bag, tmp_path / "out")) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.startswith("fwds: error: ")
    assert str(bag) in err
    assert "Traceback" not in err
