"""How close the robots came (analysis/separation.py), from a batch run's bag: the shipped
crossing keeps its followers apart with the filter and touches without it, which fails the
run (exit 1) and is named in the summary."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fwds_bringup.cli import EXIT_FAILED, EXIT_OK, main
from fwds_bringup.scenario.shipped import resolve
from tests.support.metrics_support import valid_metrics


def _crossing(tmp_path: Path, enabled: bool) -> Path:
    document = yaml.safe_load(resolve("crossing").read_text(encoding="utf-8"))
    document["timing"]["duration"] = 10.0
    document["safety"]["enabled"] = enabled
    path = tmp_path / f"crossing_{enabled}.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.parametrize("enabled", [True, False], ids=["filtered", "unfiltered"])
def test_the_crossing_touches_only_without_the_filter(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], enabled: bool) -> None:
    out = tmp_path / "run"
    code = main(["sim", str(_crossing(tmp_path, enabled)), "--out", str(out), "--no-figures"])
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
