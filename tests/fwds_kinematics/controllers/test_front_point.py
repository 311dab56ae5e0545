"""The front-point (unicycle) law (controllers/front_point.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.batch import InitialState, Timing, simulate
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.controllers.front_point import FrontPointGains, control
from fwds_kinematics.formation import Slot
from fwds_kinematics.frame import rotate
from fwds_kinematics.leader import Circle, Profile, Segment, Straight, Turn
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import ModelKind, Posture
from tests.support.kinematics_support import (
    WHEELBASE,
    angles,
    consistent_reference,
    follower_spec,
    formation_behind,
    postures_within,
)

postures = postures_within(reach=20.0, steering=math.pi / 2)


@settings(max_examples=300, deadline=None)
@given(posture=postures, nu=st.floats(-5.0, 5.0), omega=st.floats(-3.0, 3.0))
def test_zero_error_gives_the_reference_inputs_back(
    posture: Posture, nu: float, omega: float
) -> None:
    out = control(FrontPointGains(), posture, consistent_reference(posture, nu, omega), WHEELBASE)
    assert math.isclose(float(out.front_speed), nu, rel_tol=1e-12, abs_tol=1e-12)
    assert math.isclose(float(out.omega), omega, rel_tol=1e-9, abs_tol=1e-9)
    assert not bool(out.guarded)


@settings(max_examples=300, deadline=None)
@given(follower=postures, ref=postures, nu=st.floats(0.1, 5.0), omega=st.floats(-3.0, 3.0),
       beta=angles)
def test_the_law_does_not_depend_on_the_frame(
    follower: Posture, ref: Posture, nu: float, omega: float, beta: float
) -> None:
    reference = consistent_reference(ref, nu, omega)
    out = control(FrontPointGains(), follower, reference, WHEELBASE)
    b = np.asarray(beta)
    turned = Reference(rotate(ref, b), reference.nu, reference.omega, reference.psi_rate)
    out_turned = control(FrontPointGains(), rotate(follower, b), turned, WHEELBASE)
    assert math.isclose(float(out.front_speed), float(out_turned.front_speed), abs_tol=1e-9)
    assert math.isclose(float(out.omega), float(out_turned.omega), abs_tol=1e-8)


@pytest.mark.parametrize("phi", [math.pi / 2, -math.pi / 2])
def test_no_singularity_at_ninety_degrees_of_steering(phi: float) -> None:
    follower = Posture.of(0.1, -0.1, 0.3, phi)
    ref = Posture.of(0.0, 0.0, 0.2, phi - 0.1)
    out = control(FrontPointGains(), follower, consistent_reference(ref, 1.0, 0.0), WHEELBASE)
    assert math.isfinite(float(out.front_speed))
    assert math.isfinite(float(out.omega))
    assert abs(float(out.front_speed)) < 2.0
    assert not bool(out.guarded)


def test_the_law_pushes_toward_a_target_ahead_and_to_the_left() -> None:
    follower = Posture.of(0.0, 0.0, 0.0, 0.0)
    ahead = control(FrontPointGains(), follower,
                    consistent_reference(Posture.of(0.5, 0.0, 0.0, 0.0), 1.0, 0.0), WHEELBASE)
    left = control(FrontPointGains(), follower,
                   consistent_reference(Posture.of(0.0, 0.5, 0.0, 0.0), 1.0, 0.0), WHEELBASE)
    assert float(ahead.front_speed) > 1.0
    assert float(left.omega) > 0.0


def _run(segment: Segment, kind: ModelKind) -> tuple[np.ndarray, np.ndarray]:
    spec = follower_spec(ControllerName.FRONT_POINT, Slot(1.5, math.radians(30.0)), kind)
    initial = InitialState(Posture.of(0.0, 0.0, 0.0, 0.0), (Posture.of(-2.0, 0.5, 0.4, 0.0),))
    result = simulate(formation_behind(Profile((segment,)), (spec,)), initial, Timing(0.01, 12.0))
    trace = result.followers[0]
    return result.time, trace.position_error


@pytest.mark.parametrize("kind", list(ModelKind))
@pytest.mark.parametrize("segment", [Straight(2.0), Circle(2.0, 4.0), Circle(1.0, 2.0, Turn.RIGHT)])
def test_closed_loop_converges_on_a_straight_and_a_circle(
    segment: Segment, kind: ModelKind
) -> None:
    time, error = _run(segment, kind)
    assert float(error[0]) > 0.3
    assert float(np.max(error[time >= 8.0])) < 0.01
    assert float(error[-1]) < 1e-3
