"""How close the robots came (analysis/separation.py), from a batch run's bag: the shipped
crossing keeps its followers apart with the filter and touches without it, and the shipped gap
keeps them clear of the walls with it and clips them without; a contact fails the run (exit 1)
and is named in the summary."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fwds_bringup.cli import EXIT_FAILED, EXIT_OK, main
from fwds_bringup.scenario.shipped import resolve
from tests.support.metrics_support import valid_metrics


def _shipped(tmp_path: Path, name: str, enabled: bool, duration: float | None = None) -> Path:
    document = yaml.safe_load(resolve(name).read_text(encoding="utf-8"))
    if duration is not None:
        document["timing"]["duration"] = duration
    document["safety"]["enabled"] = enabled
    path = tmp_path / f"{name}_{enabled}.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize("enabled", [True, False], ids=["filtered", "unfiltered"])
def test_the_crossing_touches_only_without_the_filter(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], enabled: bool) -> None:
    out = tmp_path / "run"
    code = main(["sim", str(_shipped(tmp_path, "crossing", enabled, 10.0)), "--out", str(out),
                 "--no-figures"])
    metrics = valid_metrics(out / "metrics.json")
    separation = metrics["separation"]
    assert separation["safety_filter"] is enabled
    (pair,) = [p for p in separation["pairs"] if p["robots"] == ["follower1", "follower2"]]
    said = capsys.readouterr().out
    if enabled:
        assert code == EXIT_OK and separation["contacts"] == []
        assert pair["min_separation_m"] > 0.1
    else:
        assert code == EXIT_FAILED and pair["min_separation_m"] == 0.0
        assert separation["contacts"] == [f"follower1 and follower2 touch at "
                                          f"{pair['at_s']:.2f} s"]
        assert "contact: follower1 and follower2 touch" in said


@pytest.mark.parametrize("enabled", [True, False], ids=["filtered", "unfiltered"])
def test_the_gap_clips_its_walls_only_without_the_filter_and_each_follower_reaches_its_slot(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], enabled: bool) -> None:
    out = tmp_path / "run"
    code = main(["sim", str(_shipped(tmp_path, "gap", enabled)), "--out", str(out),
                 "--no-figures"])
    metrics = valid_metrics(out / "metrics.json")
    separation = metrics["separation"]
    clearances = separation["min_clearance_m"]
    said = capsys.readouterr().out
    if enabled:
        assert code == EXIT_OK and separation["contacts"] == []
        # The scenario's margin, a fifth of 0.5 m.
        assert all(c is not None and c > 0.1 for c in clearances.values())
        assert all(f["converged"] for f in metrics["followers"].values())
    else:
        # The triangle called at 22 s spreads the column while it is still in the gap.
        assert code == EXIT_FAILED and set(clearances.values()) == {0.0}
        assert [c.split(" touches")[0] for c in separation["contacts"]] == [
            "follower1", "follower2", "follower3"]
        assert "touches an obstacle" in said
