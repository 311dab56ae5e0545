"""Delay compensation: the leader predicted forward by a posture's age is where the leader,
holding its inputs, is that much later; and at 200 ms delay it makes the formation tighter."""

from __future__ import annotations

import numpy as np
import pytest

from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import SimResult, simulate
from fwds_kinematics.formation import LeaderMotion, position_error, target_point
from fwds_kinematics.integrate import rk4_step
from fwds_kinematics.link import Links, LinkSpec
from fwds_kinematics.models import MODELS
from fwds_kinematics.prediction import predict
from fwds_kinematics.state import DriveInput, ModelKind, Posture

DT = 0.01


def _leader(model: ModelKind) -> LeaderMotion:
    return LeaderMotion(Posture.of(1.0, 2.0, 0.4, 0.3), np.asarray(1.5), np.asarray(0.2), 0.5,
                        model)


def test_no_age_is_no_prediction() -> None:
    leader = _leader(ModelKind.FWDS)
    assert predict(leader, 0.0, DT) is leader


@pytest.mark.parametrize("model", list(ModelKind))
def test_the_prediction_is_the_leader_holding_its_inputs_that_much_later(
        model: ModelKind) -> None:
    leader = _leader(model)
    car = MODELS[model]
    held = DriveInput(car.drive_speed(leader.speed, leader.posture.phi), leader.omega)
    posture = leader.posture
    for _ in range(23):  # 0.23 s in the simulator's own steps
        posture = rk4_step(car, posture, held, leader.wheelbase, DT)
    predicted = predict(leader, 0.23, DT)
    for name in ("x", "y", "theta", "phi"):
        assert float(getattr(predicted.posture, name)) == pytest.approx(
            float(getattr(posture, name)), abs=1e-12)
    assert float(predicted.speed) == pytest.approx(float(car.front_speed(held.nu, posture.phi)))


def test_its_rate_at_no_age_is_the_front_points_velocity() -> None:
    leader, h = _leader(ModelKind.FWDS), 1e-6
    ahead = predict(leader, h, DT).posture
    psi = float(leader.posture.theta + leader.posture.phi)
    assert (float(ahead.x) - 1.0) / h == pytest.approx(1.5 * np.cos(psi), rel=1e-5)
    assert (float(ahead.y) - 2.0) / h == pytest.approx(1.5 * np.sin(psi), rel=1e-5)
    assert (float(ahead.phi) - 0.3) / h == pytest.approx(0.2, rel=1e-5)


def _formation_error(result: SimResult, follower: int, slot: object) -> np.ndarray:
    """The follower's distance from its eq. (11) point of where the leader really is."""
    x, y = target_point(result.leader.posture, slot)  # type: ignore[arg-type]
    car = result.followers[follower].car.posture
    return np.asarray(position_error(car, Posture(x, y, car.theta, car.phi)))


def test_at_200_ms_delay_prediction_makes_the_formation_tighter() -> None:
    scenario = load_scenario(resolve("default")).with_duration(12.0)
    spec = LinkSpec(delay=0.2)
    runs = {horizon: simulate(scenario.formation, scenario.initial, scenario.timing,
                              Links({f.name: spec for f in scenario.formation.followers},
                                    horizon))
            for horizon in (0.0, 0.5)}
    settled = runs[0.0].time >= 8.0
    for i, spec_i in enumerate(scenario.formation.followers):
        without, with_ = (np.sqrt(np.mean(_formation_error(runs[h], i, spec_i.slot)[settled]**2))
                          for h in (0.0, 0.5))
        assert with_ < without, (spec_i.name, with_, without)
