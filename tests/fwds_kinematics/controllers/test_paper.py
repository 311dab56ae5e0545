"""The paper's controller as printed (controllers/paper.py): it fails where the corrected
laws succeed (docs/math.md, "The paper's scenarios as they are")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwds_kinematics.batch import InitialState, SimResult, Timing, simulate
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.controllers.paper import PaperGains, control
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import ConstantInputs, Profile
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture
from tests.support.kinematics_support import WHEELBASE, follower_spec, formation_behind


def paper_simulation(name: ControllerName) -> SimResult:
    """The paper's simulation: d = 0.5, leader from (2, 1, 30 deg, -0.01) driving
    nu = 5 m/s, omega = 0.01 rad/s; followers from (1.5, 1.5, -15, 45 deg) and
    (1.5, 0.5, -15, -45 deg) at l = 1.9 m, bearings -45 and +45 deg (a triangle)."""
    gains = PaperGains(2.3, 1.3) if name is ControllerName.PAPER else None
    followers = tuple(
        follower_spec(name, Slot(1.9, math.radians(bearing)), gains=gains, label=f"follower{i}")
        for i, bearing in ((1, -45.0), (2, 45.0))
    )
    formation = formation_behind(Profile((ConstantInputs(5.0, 0.01),)), followers)
    initial = InitialState(
        Posture.of(2.0, 1.0, math.radians(30.0), -0.01),
        (Posture.of(1.5, 1.5, math.radians(-15.0), math.radians(45.0)),
         Posture.of(1.5, 0.5, math.radians(-15.0), math.radians(-45.0))),
    )
    return simulate(formation, initial, Timing(0.01, 10.0))


def test_the_paper_controller_diverges_on_the_paper_simulation() -> None:
    result = paper_simulation(ControllerName.PAPER)
    late = result.time >= 1.0
    for trace in result.followers:
        assert float(np.max(trace.position_error[late])) > 2.0
        assert float(trace.position_error[-1]) > 1.0
    assert any(bool(np.any(trace.blown_up)) for trace in result.followers)


@pytest.mark.parametrize(
    "name", [ControllerName.CASCADE, ControllerName.FRONT_POINT, ControllerName.BACKSTEPPING])
def test_the_corrected_controllers_converge_on_the_paper_simulation(name: ControllerName) -> None:
    result = paper_simulation(name)
    start = result.followers[0].position_error[0]
    assert float(start) > 1.0
    for trace in result.followers:
        assert float(np.max(trace.position_error[result.time >= 8.0])) < 0.05
        assert not np.any(trace.blown_up)
        assert not np.any(trace.diverged)


def test_printed_eq24_divides_omega_by_d_so_zero_error_returns_omega_d_over_d() -> None:
    # Eq. (24) divides by d^2 [...] instead of d [...]: at zero error the printed law gives the
    # reference steering rate divided by d (the paper's slip, reproduced on purpose).
    posture = Posture.of(1.0, 2.0, 0.2, 0.3)
    omega_d = 0.4
    reference = Reference(posture, np.asarray(1.0), np.asarray(omega_d), np.asarray(0.0))
    out = control(PaperGains(), posture, reference, WHEELBASE)
    assert math.isclose(float(out.front_speed), 1.0, rel_tol=1e-12)
    assert math.isclose(float(out.omega), omega_d / WHEELBASE, rel_tol=1e-9)
    unit = control(PaperGains(), posture, reference, 1.0)
    assert math.isclose(float(unit.omega), omega_d, rel_tol=1e-9)


def test_the_paper_controller_has_no_guard_where_its_chain_is_singular() -> None:
    # theta + phi = 90 deg: tan(psi), sec(psi) blow up and nothing is guarded
    posture = Posture.of(0.0, 0.0, 1.0, math.pi / 2 - 1.0)
    ref = Posture.of(-0.1, 0.1, 0.9, 0.5)
    out = control(PaperGains(), posture, Reference(ref, np.asarray(1.0), np.asarray(0.1),
                                                   np.asarray(0.0)), WHEELBASE)
    assert not bool(out.guarded)
    assert not (math.isfinite(float(out.front_speed)) and abs(float(out.front_speed)) < 1e6)
