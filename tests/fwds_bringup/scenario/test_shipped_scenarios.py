"""The shipped scenarios do what the README says, run through the batch simulator."""

from __future__ import annotations

import numpy as np
import pytest

from fwds_bringup.scenario.scenario import Scenario, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import FollowerTrace, SimResult
from fwds_kinematics.compiled.engine import Engine, run
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.state import ModelKind

pytestmark = pytest.mark.slow  # each test simulates whole shipped scenarios

THRESHOLD = 0.05


def _run(name: str, controller: ControllerName | None = None) -> tuple[Scenario, SimResult]:
    scenario = load_scenario(resolve(name))
    if controller is not None:
        law = LAWS[controller]
        scenario = scenario.with_controller(
            ControllerSpec(controller, law.gains_type(), law.default_reference))
    # Compiled: equal to numpy bit for bit on every shipped scenario and law, on both car
    # models (tests/fwds_kinematics/compiled), and 20 times faster on the longest.
    return scenario, run(Engine.NUMBA, scenario.formation, scenario.initial, scenario.timing)


def _convergence_time(time: np.ndarray, follower: FollowerTrace) -> float | None:
    above = np.nonzero(follower.position_error >= THRESHOLD)[0]
    if above.size == 0:
        return 0.0
    if above[-1] + 1 >= time.size:
        return None
    return float(time[above[-1] + 1])


@pytest.mark.parametrize("name", ["circle_10m_5ms", "paper_experiment", "figure_eight"])
def test_the_default_controller_brings_both_followers_under_5_cm_and_keeps_them_there(
    name: str,
) -> None:
    scenario, result = _run(name)
    assert {f.controller.name for f in scenario.formation.followers} == {
        ControllerName.FRONT_POINT}
    for follower in result.followers:
        converged_at = _convergence_time(result.time, follower)
        assert converged_at is not None, follower.car.name
        assert converged_at < 0.5 * result.time[-1]
        assert not follower.blown_up.any()
        assert not follower.diverged.any()


def test_the_10_m_circle_runs_at_least_four_laps() -> None:
    _, result = _run("circle_10m_5ms")
    heading = np.unwrap(result.leader.posture.theta)
    assert (heading[-1] - heading[0]) / (2 * np.pi) >= 4.0


@pytest.mark.parametrize("name", ["circle_10m_5ms", "figure_eight", "straight_line"])
def test_the_printed_paper_controller_fails_where_the_default_converges(name: str) -> None:
    _, result = _run(name, ControllerName.PAPER)
    failed = [_convergence_time(result.time, f) is None or f.blown_up.any()
              for f in result.followers]
    assert all(failed)


def test_the_conventional_follower_jams_where_the_fwds_follower_does_not() -> None:
    scenario, result = _run("jamming_comparison")
    by_model = {spec.robot.model: trace
                for spec, trace in zip(scenario.formation.followers, result.followers,
                                       strict=True)}
    conventional = by_model[ModelKind.CONVENTIONAL].car
    fwds = by_model[ModelKind.FWDS].car
    jam_events = int(np.sum(conventional.jammed[1:] & ~conventional.jammed[:-1]))
    assert jam_events > 0
    assert not fwds.jammed.any()
    assert np.rad2deg(np.abs(fwds.posture.phi).max()) > 85.0


@pytest.mark.parametrize("name", ["default", "straight_line", "circle_10m_5ms"])
@pytest.mark.parametrize(
    "controller", [ControllerName.FRONT_POINT, ControllerName.CASCADE, ControllerName.BACKSTEPPING])
def test_every_corrected_controller_converges_on_the_turning_and_straight_scenarios(
    name: str, controller: ControllerName
) -> None:
    _, result = _run(name, controller)
    for follower in result.followers:
        assert _convergence_time(result.time, follower) is not None, follower.car.name
