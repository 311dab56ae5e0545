"""A sweep's maps, curves and page (sweep/report.py): drawn as the sweep ends, drawn again by
``fwds sweep report DIR`` from the Parquet alone, and read right in a browser (no console
error, every figure decoded, a summary row per controller)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from fwds_bringup.sweep.report import PAGE
from fwds_bringup.sweep.runner import CHUNKS, SPEC_FILE
from tests.support.browser import opened

SPEC = {"scenario": "default", "controllers": ["front_point", "paper"], "duration": 8.0,
        "axes": {"robots.follower1.initial.x": {"grid": [-2.0, 1.0, 3]},
                 "robots.follower1.initial.theta_deg": {"uniform": [-60.0, 60.0]}},
        "samples": {"count": 3, "method": "latin", "seed": 2}}
FIGURES = {"map_robots_follower1_initial_x__robots_follower1_initial_theta_deg.png",
           "curve_robots_follower1_initial_x.png",
           "curve_robots_follower1_initial_theta_deg.png"}


def test_a_sweep_draws_its_maps_and_page_and_report_draws_them_again_from_the_parquet(
        tmp_path: Path) -> None:
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump(SPEC, sort_keys=False))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out)]) == EXIT_OK
    assert FIGURES | {PAGE} <= {p.name for p in out.iterdir()}
    for drawn in [*FIGURES, PAGE, CHUNKS, SPEC_FILE]:  # all but the Parquet
        target = out / drawn
        shutil.rmtree(target) if target.is_dir() else target.unlink()
    assert main(["sweep", "report", str(out)]) == EXIT_OK
    assert FIGURES | {PAGE} <= {p.name for p in out.iterdir()}
    with opened(out / PAGE) as seen:
        assert seen.errors == []
        widths = seen.image_widths()
        assert len(widths) == len(FIGURES) and min(widths) > 0
        assert seen.rows("table.summary") == 2


def test_report_refuses_a_folder_without_a_sweep(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "report", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "results.parquet" in capsys.readouterr().err
