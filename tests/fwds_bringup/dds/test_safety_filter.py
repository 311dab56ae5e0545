"""The safety filter over DDS: each controller filters its command from the others' posture
broadcasts of the step before (every follower broadcasting), so a lockstep run of the shipped
crossing (and of the gap, polygons and a chain) equals the batch run, filter and all; in realtime
the followers keep apart."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import pytest
from rosbags.rosbag2 import Reader

from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import load_scenario
from fwds_sim.wire.contract import MARKER_ARRAY_TYPE, MARKERS_TOPIC, RunMode, broadcast_topic
from fwds_sim.wire.markers import OBSTACLES_NS
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import domain, lockstep_equals_batch
from tests.support.metrics_support import valid_metrics

pytestmark = pytest.mark.dds


@pytest.mark.timeout(180)
def test_lockstep_with_the_safety_filter_equals_batch(tmp_path: Path) -> None:
    post = [{"circle": {"x": 6.0, "y": 3.5, "radius": 1.0}}]
    bag = lockstep_equals_batch(short_scenario(tmp_path, "crossing", 9.0, obstacles=post),
                                tmp_path / "run")
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        markers = [c for c in reader.connections if c.topic == MARKERS_TOPIC]
        _, _, raw = next(reader.messages(connections=markers))
        drawn = cast(Any, TYPESTORE.deserialize_cdr(raw, MARKER_ARRAY_TYPE))
    assert counts[broadcast_topic("follower1")] == counts[broadcast_topic("follower2")] == 901
    # The leader's driver draws the obstacle too.
    assert [m.ns for m in drawn.markers].count(OBSTACLES_NS) == 1
    separation = valid_metrics(tmp_path / "run" / "metrics.json")["separation"]
    assert separation["safety_filter"] and separation["contacts"] == []


@pytest.mark.timeout(180)
def test_realtime_followers_with_the_filter_keep_apart(tmp_path: Path) -> None:
    scenario = load_scenario(short_scenario(tmp_path, "crossing", 12.0))
    out = tmp_path / "run"
    result = run(scenario, RunOptions(out, RunMode.REALTIME, domain(), layout=Layout.SINGLE,
                                      figures=False))
    assert result.status is Status.OK
    separation = valid_metrics(out / "metrics.json")["separation"]
    (pair,) = [p for p in separation["pairs"] if p["robots"] == ["follower1", "follower2"]]
    assert pair["min_separation_m"] > 0.1 and separation["contacts"] == []


@pytest.mark.timeout(180)
def test_lockstep_through_the_gap_equals_batch_and_keeps_clear_of_the_walls(
        tmp_path: Path) -> None:
    # Past the triangle called at 22 s inside the gap, which clips the walls unfiltered.
    lockstep_equals_batch(short_scenario(tmp_path, "gap", 26.0), tmp_path / "run")
    separation = valid_metrics(tmp_path / "run" / "metrics.json")["separation"]
    assert separation["contacts"] == []
    assert all(c is not None and c > 0.1 for c in separation["min_clearance_m"].values())
