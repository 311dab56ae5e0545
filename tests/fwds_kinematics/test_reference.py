"""The feasible formation reference (reference.py): kinematic consistency by finite
differences, the trailer's steady state on a circle, and the feasibility flags."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.formation import LeaderMotion, Slot, target_point
from fwds_kinematics.reference import (
    MIN_REFERENCE_SPEED,
    Reference,
    TrailerState,
    eq11_reference,
    feasible_reference,
    start_trailer,
)
from fwds_kinematics.state import ModelKind, Posture
from tests.support.kinematics_support import (
    INTERIOR,
    STEP,
    WHEELBASE,
    car_trajectory,
    leader_motion,
    rate,
    steady_inputs,
)

MAX_STEER = math.radians(89.0)


def leader_run(
    nu: float, omega: float, start: tuple[float, float, float, float], duration: float,
    step: float = STEP,
) -> FloatArray:
    """Leader postures (4, N) at t_k = k step under constant FWDS inputs."""
    _, q = car_trajectory(ModelKind.FWDS, steady_inputs(nu, omega), start, WHEELBASE, duration,
                          step)
    return q


def run_reference(
    q: FloatArray, nu: float, omega: float, slot: Slot, trailer: TrailerState | None = None,
    step: float = STEP,
) -> tuple[list[Reference], TrailerState]:
    refs = []
    first = leader_motion(Posture.from_array(q[:, 0]), nu, omega)
    state = start_trailer(first, slot, WHEELBASE) if trailer is None else trailer
    for k in range(q.shape[1]):
        motion = leader_motion(Posture.from_array(q[:, k]), nu, omega)
        ref, state, _ = feasible_reference(motion, slot, state, WHEELBASE, MAX_STEER, step)
        refs.append(ref)
    return refs, state


def stack(refs: list[Reference]) -> dict[str, FloatArray]:
    return {
        "x": np.array([float(r.posture.x) for r in refs]),
        "y": np.array([float(r.posture.y) for r in refs]),
        "theta": np.unwrap([float(r.posture.theta) for r in refs]),
        "phi": np.unwrap([float(r.posture.phi) for r in refs]),
        "nu": np.array([float(r.nu) for r in refs]),
        "omega": np.array([float(r.omega) for r in refs]),
    }


@settings(max_examples=6, deadline=None)
@given(
    nu=st.floats(0.5, 3.0),
    omega=st.floats(-0.3, 0.3),
    phi0=st.floats(-0.4, 0.4),
    distance=st.floats(0.5, 2.0),
    bearing=st.floats(-1.0, 1.0),
    offset=st.floats(-0.8, 0.8),
)
def test_feasible_reference_is_kinematically_consistent_with_eq4(
    nu: float, omega: float, phi0: float, distance: float, bearing: float, offset: float
) -> None:
    q = leader_run(nu, omega, (0.0, 0.0, 0.3, phi0), 2.0)
    slot = Slot(distance, bearing)
    first = leader_motion(Posture.from_array(q[:, 0]), nu, omega)
    steady = start_trailer(first, slot, WHEELBASE)
    # start the virtual trailer off its steady state so the transient is exercised
    trailer = TrailerState(steady.theta_d + offset, steady.psi_d)
    s = stack(run_reference(q, nu, omega, slot, trailer)[0])
    assume(float(np.min(s["nu"])) > 0.05)
    psi = s["theta"][INTERIOR] + s["phi"][INTERIOR]
    np.testing.assert_allclose(rate(s["x"]), s["nu"][INTERIOR] * np.cos(psi), atol=1e-6)
    np.testing.assert_allclose(rate(s["y"]), s["nu"][INTERIOR] * np.sin(psi), atol=1e-6)
    # (the trailer's integration is first order in STEP while the target's speed changes; see
    # test_trailer_integration_is_better_than_first_order_in_the_step)
    trailer_rate = s["nu"][INTERIOR] * np.sin(s["phi"][INTERIOR]) / WHEELBASE
    np.testing.assert_allclose(rate(s["theta"]), trailer_rate, atol=1e-3)
    np.testing.assert_allclose(rate(s["phi"]), s["omega"][INTERIOR], atol=1e-3)
    # it keeps the eq. (11) target point
    x_d, y_d = target_point(Posture.from_array(q), slot)
    np.testing.assert_array_equal(s["x"], x_d)
    np.testing.assert_array_equal(s["y"], y_d)


def _trailer_residual(step: float) -> float:
    """Max |theta_d' - nu_d sin(phi_d) / d| along a spiralling leader, sampled every step."""
    q = leader_run(1.0, 0.25, (0.0, 0.0, 0.3, 0.0), 2.0, step)
    s = stack(run_reference(q, 1.0, 0.25, Slot(0.5, 0.0), step=step)[0])
    trailer_rate = s["nu"][INTERIOR] * np.sin(s["phi"][INTERIOR]) / WHEELBASE
    return float(np.max(np.abs(rate(s["theta"], step) - trailer_rate)))


def test_trailer_integration_is_better_than_first_order_in_the_step() -> None:
    # feasible_reference advances the trailer with RK4 and a linearly extrapolated path
    # direction, but holds the target's speed over the step: while that speed changes, the
    # trailer's heading drifts from nu_d sin(phi_d) / d by O(step) instead of O(step^2).
    coarse, fine = _trailer_residual(2e-3), _trailer_residual(1e-3)
    assert coarse / fine > 3.0


def circle_fit(x: FloatArray, y: FloatArray) -> tuple[float, float, float]:
    """Least-squares circle through the points: centre and radius."""
    a = np.column_stack([x, y, np.ones_like(x)])
    sol, *_ = np.linalg.lstsq(a, x**2 + y**2, rcond=None)
    cx, cy = sol[0] / 2.0, sol[1] / 2.0
    return float(cx), float(cy), float(math.sqrt(sol[2] + cx**2 + cy**2))


@settings(max_examples=10, deadline=None)
@given(
    phi_l=st.one_of(st.floats(-0.8, -0.1), st.floats(0.1, 0.8)),
    distance=st.floats(0.3, 2.0),
    bearing=st.floats(-math.pi, math.pi),
)
def test_start_trailer_gives_the_steady_state_on_a_circle(
    phi_l: float, distance: float, bearing: float
) -> None:
    nu = 1.5
    q = leader_run(nu, 0.0, (0.5, 0.5, 0.2, phi_l), 1.5)
    slot = Slot(distance, bearing)
    x_d, y_d = target_point(Posture.from_array(q), slot)
    _, _, radius = circle_fit(x_d, y_d)
    assume(radius > WHEELBASE * 1.05)
    refs, _ = run_reference(q, nu, 0.0, slot)
    s = stack(refs)
    # steering constant: the trailer starts, and stays, in its steady state
    assert float(np.ptp(s["phi"])) < 1e-9
    assert float(np.max(np.abs(s["omega"]))) < 1e-9
    # and its steady steering is the one a car needs on that circle: sin(phi_d) = d / R
    turn = math.copysign(1.0, phi_l)
    assert math.isclose(math.sin(float(s["phi"][0])), turn * WHEELBASE / radius, rel_tol=1e-6)
    # the target point turns at the leader's yaw rate, so its speed is R theta_L'
    yaw = nu * math.sin(phi_l) / WHEELBASE
    np.testing.assert_allclose(s["nu"], radius * abs(yaw), rtol=1e-6)


def _circle_leader(phi_l: float) -> tuple[LeaderMotion, tuple[float, float]]:
    """A leader holding phi_l at 1 m/s, and the centre of its turn (rear-axle ICR)."""
    leader = Posture.of(0.0, 0.0, 0.0, phi_l)
    x_r, y_r = leader.rear_axle(WHEELBASE)
    centre = (float(x_r), float(y_r) + WHEELBASE / math.tan(phi_l))
    return leader_motion(leader, 1.0, 0.0), centre


@settings(max_examples=300, deadline=None)
@given(distance=st.floats(0.05, 3.0), bearing=st.floats(-math.pi, math.pi))
def test_feasibility_flags_a_target_path_tighter_than_the_wheelbase(
    distance: float, bearing: float
) -> None:
    motion, centre = _circle_leader(math.radians(60.0))
    slot = Slot(distance, bearing)
    x_d, y_d = target_point(motion.posture, slot)
    radius = math.hypot(float(x_d) - centre[0], float(y_d) - centre[1])
    speed = radius * float(motion.yaw_rate)
    assume(abs(radius - WHEELBASE) > 1e-6 and speed > 2.0 * MIN_REFERENCE_SPEED)
    trailer = start_trailer(motion, slot, WHEELBASE)
    ref, _, feasibility = feasible_reference(motion, slot, trailer, WHEELBASE, MAX_STEER, 0.01)
    assert bool(feasibility.inside_turning_radius) == (radius < WHEELBASE)
    assert not bool(feasibility.stalled)
    assert math.isclose(float(ref.nu), speed, rel_tol=1e-9)
    if radius < WHEELBASE:
        assert any("turning radius" in p for p in feasibility.problems())


def test_feasibility_flags_a_stalled_target() -> None:
    still = leader_motion(Posture.of(1.0, 1.0, 0.5, 0.2), 0.0, 0.0)
    slot = Slot(1.0, 0.3)
    trailer = start_trailer(still, slot, WHEELBASE)
    ref, after, feasibility = feasible_reference(still, slot, trailer, WHEELBASE, MAX_STEER, 0.01)
    assert bool(feasibility.stalled)
    assert any("stalls" in p for p in feasibility.problems())
    assert np.all(np.isfinite(ref.posture.as_array()))
    assert float(ref.nu) == 0.0
    assert float(after.theta_d) == float(trailer.theta_d)
    # a target at the centre of the leader's turn is stalled too, though the leader moves
    motion, centre = _circle_leader(math.radians(60.0))
    dx, dy = float(motion.posture.x) - centre[0], float(motion.posture.y) - centre[1]
    at_centre = Slot(math.hypot(dx, dy), math.atan2(dy, dx) - float(motion.posture.theta))
    _, _, feasibility = feasible_reference(motion, at_centre, start_trailer(motion, at_centre,
                                           WHEELBASE), WHEELBASE, MAX_STEER, 0.01)
    assert bool(feasibility.stalled)


def test_a_moving_feasible_target_has_no_problems() -> None:
    motion = leader_motion(Posture.of(0.0, 0.0, 0.4, 0.05), 2.0, 0.0)
    slot = Slot(1.9, math.radians(-45.0))
    _, _, feasibility = feasible_reference(motion, slot, start_trailer(motion, slot, WHEELBASE),
                                           WHEELBASE, MAX_STEER, 0.01)
    assert feasibility.problems() == []


def test_feasibility_flags_a_reference_steering_angle_beyond_the_limit() -> None:
    motion = leader_motion(Posture.of(0.0, 0.0, 0.0, 0.0), 1.0, 0.0)
    slot = Slot(1.0, 0.0)
    steady = start_trailer(motion, slot, WHEELBASE)
    bent = TrailerState(steady.theta_d + 1.6, steady.psi_d)
    ref, _, feasibility = feasible_reference(motion, slot, bent, WHEELBASE, MAX_STEER, 0.01)
    assert abs(float(ref.posture.phi)) > MAX_STEER
    assert bool(feasibility.steering_beyond_limit)
    assert any("steering limit" in p for p in feasibility.problems())


def test_eq11_reference_copies_the_leader_heading_and_steering() -> None:
    leader = Posture.of(2.0, 1.0, 0.5, -0.2)
    motion = leader_motion(leader, 5.0, 0.01)
    ref = eq11_reference(motion, Slot(1.9, 0.7))
    assert float(ref.posture.theta) == 0.5
    assert float(ref.posture.phi) == -0.2
    assert float(ref.nu) == 5.0
    assert float(ref.omega) == 0.01
