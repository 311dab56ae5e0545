"""Per-event metrics (analysis/metrics.py, event_metrics): each event's window and the
followers it touched, from a batch run of the default formation reshaped twice."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from fwds_bringup.analysis.pipeline import write_all
from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.scenario.scenario import parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import simulate
from tests.support.metrics_support import valid_metrics


@pytest.fixture(scope="module")
def reshaped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    document = yaml.safe_load(resolve("default").read_text(encoding="utf-8"))
    document["timing"]["duration"] = 20.0
    document["events"] = [
        {"t": 6.0, "slot": {"robot": "follower1", "distance": 2.5, "bearing_deg": 0.0}},
        {"t": 12.0, "shape": {"kind": "line", "spacing": 1.9}}]
    scenario = parse_scenario(yaml.safe_dump(document), "reshaped")
    out = tmp_path_factory.mktemp("events") / "run"
    write_all(scenario, simulate(scenario.formation, scenario.initial, scenario.timing), out,
              figures=False)
    return out


def test_each_event_has_its_window_and_the_followers_it_touched(reshaped: Path) -> None:
    metrics = valid_metrics(reshaped / "metrics.json")
    slot, shape = metrics["events"]
    assert (slot["kind"], slot["t_s"], slot["window_end_s"]) == ("slot", 6.0, 12.0)
    assert list(slot["followers"]) == ["follower1"]
    assert (shape["kind"], shape["t_s"], shape["window_end_s"]) == ("shape", 12.0, 20.0)
    assert list(shape["followers"]) == ["follower1", "follower2"]


def test_an_events_figures_are_those_of_its_window(reshaped: Path) -> None:
    metrics = json.loads((reshaped / "metrics.json").read_text())
    run = read_run(reshaped / "bag")
    controller = run.followers["follower1"]
    threshold = metrics["threshold_m"]
    window = (controller.time >= 6.0) & (controller.time < 12.0)
    entry = metrics["events"][0]["followers"]["follower1"]
    assert entry["peak_position_error_m"] == pytest.approx(
        float(np.max(controller.position_error[window])))
    # The slot moved, so the error grew past the threshold, and then settled in the window.
    assert entry["peak_position_error_m"] > threshold
    settle = 6.0 + entry["reconvergence_time_s"]
    after = window & (controller.time >= settle)
    assert np.all(controller.position_error[after] < threshold)
    just_before = window & (controller.time < settle)
    assert controller.position_error[just_before][-1] >= threshold
