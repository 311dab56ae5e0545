"""docs/api.md's examples run as written, each in a fresh interpreter (the second over DDS),
and leave what they say they write; the API refuses a figure it does not draw."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from fwds_bringup import api
from tests.support.bringup_support import run_sim

PAGE = Path(__file__).resolve().parents[2] / "docs" / "api.md"


def examples() -> list[str]:
    return re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.DOTALL)


def _run(code: str, folder: Path) -> str:
    done = subprocess.run([sys.executable, "-c", code], cwd=folder, capture_output=True,
                          text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.mark.slow  # a fresh interpreter, two batch runs and a report: seconds
def test_the_batch_example_runs_and_writes_what_it_says(tmp_path: Path) -> None:
    printed = _run(examples()[0], tmp_path)
    assert "default" in printed and "s to converge" in printed
    assert (tmp_path / "runs" / "api" / "bag" / "metadata.yaml").is_file()
    assert (tmp_path / "runs" / "api" / "my_position_error.png").stat().st_size > 1000
    assert (tmp_path / "runs" / "api-report" / "report.html").is_file()


@pytest.mark.dds
@pytest.mark.timeout(300)
def test_the_dds_example_runs_the_nodes_and_records_them(tmp_path: Path) -> None:
    printed = _run(examples()[1], tmp_path)
    assert "Status.OK" in printed
    assert (tmp_path / "runs" / "api-dds" / "bag" / "metadata.yaml").is_file()


def test_every_figure_the_api_names_draws_and_another_is_refused(tmp_path: Path) -> None:
    run = api.read_run(run_sim(tmp_path, "straight_line", 1.0) / "bag")
    for name in api.FIGURES:
        assert api.figure(name, run).axes
    with pytest.raises(ValueError, match="trajectories"):
        api.figure("nope", run)


def test_the_metrics_of_a_read_run_are_those_fwds_sim_wrote(tmp_path: Path) -> None:
    import json

    out = run_sim(tmp_path, "straight_line", 1.0)
    assert api.metrics(api.read_run(out / "bag")) == json.loads(
        (out / "metrics.json").read_text())
