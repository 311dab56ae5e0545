"""``fwds report``: the metrics a run wrote, again from its bag; a damaged bag exits 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from tests.support.bringup_support import short_scenario


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("report")
    scenario = short_scenario(folder, "default", 4.0, convergence_threshold=0.1)
    assert main(["sim", str(scenario), "--out", str(folder / "run")]) == EXIT_OK
    return folder / "run"


def test_report_on_a_bag_gives_the_metrics_the_run_wrote(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    assert main(["report", str(run_dir / "bag"), "--out", str(out)]) == EXIT_OK
    written = json.loads((run_dir / "metrics.json").read_text())
    reported = json.loads((out / "metrics.json").read_text())
    assert reported == written
    assert reported["threshold_m"] == 0.1
    assert len(list(out.glob("fig4*.png"))) == 4


def test_report_on_a_damaged_bag_exits_2_naming_it(run_dir: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    damaged = tmp_path / "damaged"
    shutil.copytree(run_dir / "bag", damaged)
    (mcap_file,) = damaged.glob("*.mcap")
    mcap_file.write_bytes(b"not an mcap file")
    assert main(["report", str(damaged), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    assert "damaged" in capsys.readouterr().err


def test_report_on_a_missing_bag_exits_2(tmp_path: Path) -> None:
    assert main(["report", str(tmp_path / "none"), "--out", str(tmp_path / "out")]) == (
        EXIT_BAD_INPUT)
