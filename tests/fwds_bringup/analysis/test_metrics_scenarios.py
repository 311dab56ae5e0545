"""Metrics and warnings of scenarios unlike the shipped ones: a leader standing still, a
follower stopped by the divergence guard from the start, one infeasible throughout, short
jams; each run as ``fwds sim`` runs it (simulate, then the bag, then metrics from the bag)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from fwds_bringup.analysis.metrics import held_time
from fwds_bringup.analysis.metrics_model import Metrics
from fwds_bringup.analysis.pipeline import feasibility_warnings, write_all
from fwds_bringup.analysis.recontrol import statuses
from fwds_bringup.bag.reader import read_bag
from fwds_bringup.scenario.scenario import Scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import SimResult, simulate
from fwds_sim.wire.contract import controller_state_topic
from tests.support.metrics_support import valid_metrics


def _scenario(name: str, **changes: object) -> Scenario:
    """The shipped scenario ``name`` with top-level keys replaced by ``changes``."""
    document = yaml.safe_load(resolve(name).read_text(encoding="utf-8"))
    document.update(changes)
    return parse_scenario(yaml.safe_dump(document), f"{name} (edited)")


def _sim(scenario: Scenario, out: Path) -> tuple[SimResult, Metrics]:
    """The batch result and the metrics.json ``fwds sim`` writes for it (schema-checked)."""
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    summary = write_all(scenario, result, out)
    assert valid_metrics(summary.metrics_file) == summary.metrics
    return result, summary.metrics


def test_a_leader_standing_still_warns_of_the_stall_for_as_long_as_it_stands() -> None:
    scenario = _scenario("straight_line", leader_profile=[{"kind": "straight", "speed": 0.0}],
                         timing={"dt": 0.01, "duration": 20.0})
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    assert feasibility_warnings(result) == [
        f"{name}: target speed near zero: the reference stalls (stalled for 20.00 s)"
        for name in ("follower1", "follower2")]


@pytest.mark.slow  # a whole batch run and report: seconds
def test_a_follower_infeasible_throughout_a_60_s_run_is_infeasible_for_60_s() -> None:
    # A steering limit of 80 deg under a target that needs 86.4 deg from the first sample.
    limits = {"max_speed": 1.0, "max_steer_rate": 2.0, "max_steer_deg": 80.0,
              "jam_angle_deg": 85.0}
    scenario = _scenario("jamming_comparison",
                         defaults={"wheelbase": 0.5, "wheel_radius": 0.05, "limits": limits})
    assert scenario.timing.duration == 60.0
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    assert all(follower.infeasible.all() for follower in result.followers)
    assert feasibility_warnings(result) == [
        f"{name}: reference steering angle beyond the follower's steering limit "
        f"(infeasible for 60.00 s)" for name in ("conventional", "fwds")]


def test_a_follower_stopped_by_the_guard_from_the_start_is_never_saturated(
        tmp_path: Path) -> None:
    # Both followers start more than 0.1 m off their slots: the guard stops them at t = 0.
    scenario = _scenario("straight_line",
                         timing={"dt": 0.01, "duration": 3.0, "divergence_distance": 0.1})
    result, metrics = _sim(scenario, tmp_path)
    messages = read_bag(tmp_path / "bag").messages
    for trace in result.followers:
        assert trace.diverged.all()
        assert not np.any(trace.car.command.nu)
        assert trace.car.saturated.any()  # the limits' flag, of the raw command
        entry = metrics["followers"][trace.car.name]
        assert (entry["diverged"], entry["diverged_time_s"]) == (True, 0.0)
        assert entry["saturation_time_s"] == 0.0
        # recontrol's comparison times saturation as metrics.json does.
        topic = controller_state_topic(trace.car.name)
        samples = statuses([m.raw for m in messages if m.topic == topic])
        assert len(samples) == result.time.size
        assert not any(sample.saturated for sample in samples)


@pytest.mark.slow  # a whole batch run and report: seconds
def test_the_time_jammed_is_measured_at_every_step_not_at_the_car_status_rate(
        tmp_path: Path) -> None:
    # The conventional follower jams at 18.60 s for 0.72 s: a status every 0.1 s sees 0.80 s.
    scenario = _scenario("jamming_comparison", timing={"dt": 0.01, "duration": 20.0})
    result, metrics = _sim(scenario, tmp_path)
    for trace in result.followers:
        entry = metrics["followers"][trace.car.name]
        assert entry["jammed_time_s"] == pytest.approx(held_time(result.time, trace.car.jammed),
                                                       abs=1e-9)
    assert metrics["followers"]["conventional"]["jammed_time_s"] == pytest.approx(0.72)
    assert metrics["followers"]["conventional"]["jam_events"] == 1
