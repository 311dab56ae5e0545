"""The tree is clean under the project's ruff and mypy settings (pyproject.toml)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _targets() -> list[str]:
    return [name for name in ("src", "tests", "benchmarks") if (ROOT / name).is_dir()]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    # sys.executable -m: the pinned tools of this venv, whatever is first on PATH.
    return subprocess.run(
        [sys.executable, "-m", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )


def test_ruff_reports_no_problems() -> None:
    result = _run("ruff", "check", "--no-cache", *_targets())
    assert result.returncode == 0, f"ruff check failed:\n{result.stdout}{result.stderr}"


def test_mypy_reports_no_errors() -> None:
    result = _run("mypy", *_targets())
    assert result.returncode == 0, f"mypy failed:\n{result.stdout}{result.stderr}"
