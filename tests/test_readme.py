"""The README's tour runs as written: every command of its "A short tour" block, in order, from
the repository's root, exits 0 (``runs/tour/`` is this test's; the hosts line needs root, as
CI has)."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOUR_OUT = ROOT / "runs" / "tour"


def tour() -> list[str]:
    """The commands of the README's tour, one per line."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("\n## A short tour\n", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```bash\n(.*?)```", section, re.DOTALL)
    assert block is not None, "the tour has no bash block"
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_the_tour_is_short_and_writes_only_under_its_folder() -> None:
    commands = tour()
    assert 5 <= len(commands) <= 12
    assert all(c.startswith("./fwds ") for c in commands)
    assert all("runs/tour/" in c for c in commands if "--out" in c)


def test_the_readme_is_for_a_newcomer() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b", text)  # no dates: history lives in git
    assert "make demo" in text and "make test" in text


@pytest.mark.dds
@pytest.mark.timeout(600)
def test_every_command_of_the_tour_runs_as_written() -> None:
    shutil.rmtree(TOUR_OUT, ignore_errors=True)
    try:
        for command in tour():
            done = subprocess.run(["bash", "-c", command], cwd=ROOT, capture_output=True,
                                  text=True, timeout=300, check=False)
            assert done.returncode == 0, f"{command}\n{done.stdout}\n{done.stderr}"
        assert (TOUR_OUT / "report" / "report.html").is_file()
    finally:
        shutil.rmtree(TOUR_OUT, ignore_errors=True)
