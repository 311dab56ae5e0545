"""Running a sweep (sweep/runner.py, ``fwds sweep``): a sample of its rows equal separate
``fwds sim`` runs of the same cases, two workers give the in-process rows, a resume after an
interruption gives the uninterrupted sweep's Parquet, and a case that cannot run is a row with
its error."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest
import yaml

from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from fwds_bringup.sweep.runner import CHUNKS, RESULTS, SweepOptions, sweep
from fwds_bringup.sweep.spec import load_spec
from tests.support.dds_support import ROOT

SPEC = {"scenario": "default", "controllers": ["front_point", "paper"], "duration": 12.0,
        "axes": {"robots.follower1.initial.x": {"grid": [-2.0, 1.0, 3]},
                 "robots.follower1.initial.theta_deg": {"uniform": [-60.0, 60.0]}},
        "samples": {"count": 2, "method": "latin", "seed": 1}, "chunk": 4}
"""12 cases in 3 chunks: the printed paper law diverges from some, front_point from none."""


def _spec(folder: Path, **changes: Any) -> Path:
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump({**SPEC, **changes}))
    return path


def _rows(results: Path) -> list[dict[str, Any]]:
    return list(pq.read_table(results).to_pylist())


@pytest.fixture(scope="module")
def swept(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, Any]]]:
    folder = tmp_path_factory.mktemp("sweep")
    assert main(["sweep", str(_spec(folder)), "--out", str(folder / "out")]) == EXIT_OK
    return folder, _rows(folder / "out" / RESULTS)


def test_each_row_is_what_fwds_sim_measures_of_that_case_worst_over_its_followers(
        swept: tuple[Path, list[dict[str, Any]]]) -> None:
    folder, rows = swept
    spec = load_spec(folder / "spec.yaml")
    assert [r["case"] for r in rows] == list(range(12))
    assert {r["controller"] for r in rows} == {"front_point", "paper"}
    for case in (spec.cases()[i] for i in (0, 5, 11)):
        scenario = folder / f"case{case.index}.yaml"
        scenario.write_text(yaml.safe_dump(spec.document(case)))
        out = folder / f"sim{case.index}"
        main(["sim", str(scenario), "--out", str(out), "--no-figures"])
        followers = json.loads((out / "metrics.json").read_text())["followers"].values()
        row = rows[case.index]
        assert row["converged"] == all(f["converged"] for f in followers)
        for key in ("rms_position_error_m", "final_position_error_m", "max_abs_omega",
                    "saturation_time_s"):
            assert row[key] == max(f[key] for f in followers), (case.index, key)
        # The bag's speed is read back from the odometry's body-frame velocity.
        assert row["max_abs_nu"] == pytest.approx(max(f["max_abs_nu"] for f in followers),
                                                  rel=1e-14)
        assert row["diverged"] == any(f["diverged"] for f in followers)
        assert row["blown_up"] == any(f["blown_up"] for f in followers)
        assert row["jam_events"] == sum(f["jam_events"] for f in followers)
        if row["converged"]:
            assert row["convergence_time_s"] == max(f["convergence_time_s"] for f in followers)


def test_two_workers_give_the_rows_of_one(swept: tuple[Path, list[dict[str, Any]]],
                                          tmp_path: Path) -> None:
    folder, rows = swept
    assert main(["sweep", str(folder / "spec.yaml"), "--out", str(tmp_path / "two"),
                 "--workers", "2"]) == EXIT_OK
    assert _rows(tmp_path / "two" / RESULTS) == rows


def test_a_resume_runs_only_the_unfinished_chunks_and_gives_the_same_parquet(
        swept: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    folder, rows = swept
    spec = load_spec(folder / "spec.yaml")
    out = tmp_path / "cut"
    sweep(spec, SweepOptions(out))
    # As if stopped after the first chunk: the others and the whole file not written.
    for late in sorted((out / CHUNKS).iterdir())[1:]:
        late.unlink()
    (out / RESULTS).unlink()
    resumed = sweep(spec, SweepOptions(out, resume=True))
    assert resumed.ran == 8 and _rows(out / RESULTS) == rows
    # Without --resume a sweep does not write over another.
    assert main(["sweep", str(folder / "spec.yaml"), "--out", str(out)]) == EXIT_BAD_INPUT


def test_a_resume_refuses_another_spec(swept: tuple[Path, list[dict[str, Any]]],
                                       tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    folder, _ = swept
    other = _spec(tmp_path, chunk=5)
    code = main(["sweep", str(other), "--out", str(folder / "out"), "--resume"])
    assert code == EXIT_BAD_INPUT and "resume only the same sweep" in capsys.readouterr().err


def test_a_case_that_cannot_run_is_a_row_with_its_error(tmp_path: Path) -> None:
    # The extremes (checked before the sweep) are fine; the middle value is refused.
    spec = _spec(tmp_path, controllers=["front_point"], duration=2.0, samples={"count": 0},
                 axes={"robots.follower1.slot.distance": {"list": [1.5, -1.0, 2.0]}})
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == EXIT_OK
    rows = _rows(tmp_path / "out" / RESULTS)
    assert [r["error"] is None for r in rows] == [True, False, True]
    assert "robots.follower1.slot.distance" in rows[1]["error"]
    assert rows[1]["converged"] is None and rows[0]["converged"] is not None


def _one_case(folder: Path, spec_document: dict[str, Any]
              ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The row of a sweep of one case, and the followers of ``fwds sim``'s metrics of it."""
    spec_path = folder / "one.yaml"
    spec_path.write_text(yaml.safe_dump(spec_document))
    assert main(["sweep", str(spec_path), "--out", str(folder / "out")]) == EXIT_OK
    (row,) = _rows(folder / "out" / RESULTS)
    spec = load_spec(spec_path)
    (case,) = spec.cases()
    scenario = folder / "case.yaml"
    scenario.write_text(yaml.safe_dump(spec.document(case)))
    main(["sim", str(scenario), "--out", str(folder / "sim"), "--no-figures"])
    metrics = json.loads((folder / "sim" / "metrics.json").read_text())
    return row, list(metrics["followers"].values())


def test_a_conventional_cars_jams_are_counted_as_fwds_sim_counts_them(tmp_path: Path) -> None:
    row, followers = _one_case(tmp_path, {
        "scenario": "jamming_comparison", "duration": 20.0,
        "axes": {"robots.conventional.initial.x": {"list": [-1.0]}}})
    assert row["jam_events"] == sum(f["jam_events"] for f in followers) > 0


def test_a_case_over_an_impaired_link_has_fwds_sims_link_numbers(tmp_path: Path) -> None:
    row, followers = _one_case(tmp_path, {
        "scenario": "default", "controllers": ["front_point"], "duration": 6.0,
        "axes": {"links.posture.loss": {"list": [0.3]}, "links.posture.delay": {"list": [0.1]},
                 "links.prediction.kind": {"list": ["none"]}}})
    links = [f["link"] for f in followers]
    # Lost, not merely still on its way at the end: the last 0.1 s are in flight.
    assert row["posture_lost"] == sum(link["lost"] for link in links) > 0
    for key in ("stale_time_s", "rms_slot_error_m", "max_slot_error_m"):
        assert row[key] == max(link[key] for link in links), key
    assert 0.0 < row["final_slot_error_m"] <= row["max_slot_error_m"]


def test_a_perfect_link_leaves_the_link_columns_empty(
        swept: tuple[Path, list[dict[str, Any]]]) -> None:
    _, rows = swept
    assert all(r[key] is None for r in rows for key in (
        "posture_lost", "stale_time_s", "rms_slot_error_m", "final_slot_error_m"))


def test_a_local_dask_cluster_of_two_workers_gives_the_rows_of_one_process(
        swept: tuple[Path, list[dict[str, Any]]], tmp_path: Path) -> None:
    folder, rows = swept
    # In a process of its own: dask.distributed leaves threads running in its client's
    # process, and later tests in this one would then not fork (engine.start).
    subprocess.run([sys.executable, "-m", "fwds_bringup.cli", "sweep", str(folder / "spec.yaml"),
                    "--out", str(tmp_path / "dask"), "--dask", "local:2"], check=True,
                   timeout=300, cwd=ROOT)
    assert _rows(tmp_path / "dask" / RESULTS) == rows


def test_a_bad_dask_address_is_refused_naming_it(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", str(_spec(tmp_path)), "--out", str(tmp_path / "out"),
                 "--dask", "local:none"]) == EXIT_BAD_INPUT
    assert "--dask" in capsys.readouterr().err
