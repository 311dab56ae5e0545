"""The mpc law over DDS: a lockstep run equals the batch run (the controller node runs the
same planner, warm starts and all), alone and planning clear of the other robots and an
obstacle, and says its solves in the bag; in realtime the followers converge, each solve
within its budget or handed on."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fwds_bringup.cli import EXIT_OK, main
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import load_scenario
from fwds_sim.wire.contract import RunMode
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import domain, lockstep_equals_batch
from tests.support.metrics_support import valid_metrics

pytestmark = pytest.mark.dds


def _on_mpc(folder: Path, duration: float, control_every: int = 1) -> Path:
    path = short_scenario(folder, "default", duration, controller={"name": "mpc"})
    document = yaml.safe_load(path.read_text())
    document["timing"]["control_every"] = control_every
    path.write_text(yaml.safe_dump(document))
    return path


@pytest.mark.timeout(180)
def test_a_lockstep_run_on_the_planner_equals_batch_and_records_its_solves(
        tmp_path: Path) -> None:
    # Every other step a control step: the steps between reuse its report, not its solve.
    scenario = _on_mpc(tmp_path, 3.0, control_every=2)
    lockstep_equals_batch(scenario, tmp_path / "run")
    assert main(["sim", str(scenario), "--out", str(tmp_path / "sim"),
                 "--no-figures"]) == EXIT_OK
    over_dds, batch = (valid_metrics(tmp_path / name / "metrics.json")["followers"]
                       for name in ("run", "sim"))
    for name, follower in over_dds.items():
        planner = follower["planner"]
        # A solve per control step, none handed to the fallback law.
        assert planner["solves"] == batch[name]["planner"]["solves"] == 151
        assert planner["fallbacks"] == 0 and follower["saturation_time_s"] == 0.0


@pytest.mark.timeout(180)
def test_realtime_followers_on_the_planner_converge_and_say_how_long_it_solved(
        tmp_path: Path) -> None:
    scenario = load_scenario(_on_mpc(tmp_path, 8.0))
    out = tmp_path / "run"
    result = run(scenario, RunOptions(out, RunMode.REALTIME, domain(), layout=Layout.SINGLE,
                                      figures=False))
    assert result.status is Status.OK
    metrics = valid_metrics(out / "metrics.json")
    assert metrics["all_converged"]
    for follower in metrics["followers"].values():
        planner = follower["planner"]
        median, longest = planner["solve_time_p50_s"], planner["solve_time_max_s"]
        # A solve past its budget (most of the period) hands the step on: a few may, on a
        # loaded machine, and the formation converges all the same.
        assert planner["solves"] > 0 and planner["fallbacks"] < 0.1 * planner["solves"]
        assert median is not None and longest is not None and 0.0 < median <= longest


@pytest.mark.timeout(240)
def test_lockstep_on_the_planner_clear_of_the_others_and_a_post_equals_batch(
        tmp_path: Path) -> None:
    # The shipped crossing with a post in the way: each planner keeps clear of the other
    # follower's predicted path, the leader's and the post, over its horizon.
    post = [{"circle": {"x": 6.0, "y": 3.5, "radius": 1.0}}]
    scenario = short_scenario(tmp_path, "crossing", 6.0, obstacles=post,
                              controller={"name": "mpc"})
    lockstep_equals_batch(scenario, tmp_path / "run")
    metrics = valid_metrics(tmp_path / "run" / "metrics.json")
    assert metrics["separation"]["contacts"] == []
    for follower in metrics["followers"].values():
        assert follower["planner"]["solves"] == 601
