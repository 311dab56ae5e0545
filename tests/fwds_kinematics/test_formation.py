"""The eq. (11) target and the eq. (12) error (formation.py)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.formation import (
    LeaderMotion,
    Slot,
    eq11_posture,
    position_error,
    target_derivatives,
    target_point,
    tracking_error,
)
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import ModelKind, Posture
from tests.support.kinematics_support import (
    INTERIOR,
    angles,
    car_trajectory,
    leader_motion,
    postures_within,
    rate,
    second_rate,
    steady_inputs,
)

postures = postures_within(reach=100.0, steering=1.5)


@settings(max_examples=300, deadline=None)
@given(leader=postures, distance=st.floats(0.1, 10.0))
def test_target_point_at_bearing_zero_is_l_behind_the_leader_along_its_heading(
    leader: Posture, distance: float
) -> None:
    x_d, y_d = target_point(leader, Slot(distance, 0.0))
    dx, dy = float(leader.x - x_d), float(leader.y - y_d)
    heading = float(leader.theta)
    along = dx * math.cos(heading) + dy * math.sin(heading)
    across = -dx * math.sin(heading) + dy * math.cos(heading)
    assert math.isclose(along, distance, rel_tol=1e-9, abs_tol=1e-9)
    assert abs(across) < 1e-9


@settings(max_examples=300, deadline=None)
@given(leader=postures, distance=st.floats(0.1, 10.0), bearing=angles)
def test_target_point_lies_at_distance_l_and_bearing_varphi_from_the_leader(
    leader: Posture, distance: float, bearing: float
) -> None:
    x_d, y_d = target_point(leader, Slot(distance, bearing))
    dx, dy = float(leader.x - x_d), float(leader.y - y_d)
    assert math.isclose(math.hypot(dx, dy), distance, rel_tol=1e-9)
    seen = math.atan2(dy, dx) - float(leader.theta)
    assert abs(math.remainder(seen - bearing, 2.0 * math.pi)) < 1e-7


def test_the_paper_triangle_puts_followers_behind_left_and_behind_right() -> None:
    leader = Posture.of(0.0, 0.0, 0.0, 0.0)
    _, y1 = target_point(leader, Slot(1.9, math.radians(-45.0)))
    x2, y2 = target_point(leader, Slot(1.9, math.radians(45.0)))
    assert float(x2) < 0.0
    assert float(y1) > 0.0 > float(y2)


@settings(max_examples=15, deadline=None)
@given(
    model=st.sampled_from(list(ModelKind)),
    nu=st.floats(0.3, 3.0),
    omega=st.floats(-0.5, 0.5),
    theta0=angles,
    phi0=st.floats(-0.9, 0.9),
    distance=st.floats(0.2, 3.0),
    bearing=angles,
    wheelbase=st.floats(0.3, 1.5),
)
def test_target_derivatives_agree_with_finite_differences_along_a_leader_trajectory(
    model: ModelKind, nu: float, omega: float, theta0: float, phi0: float, distance: float,
    bearing: float, wheelbase: float,
) -> None:
    # A conventional leader holds its rear speed, so its front point speeds up as it steers.
    _, q = car_trajectory(model, steady_inputs(nu, omega), (1.0, -2.0, theta0, phi0),
                          wheelbase, 1.0)
    slot = Slot(distance, bearing)
    x_d, y_d = target_point(Posture.from_array(q), slot)
    leader = Posture.from_array(q[:, INTERIOR])
    front_speed = MODELS[model].front_speed(np.full(leader.x.shape, nu), leader.phi)
    motion = LeaderMotion(leader, front_speed, np.full(leader.x.shape, omega), wheelbase, model)
    dx, dy, ddx, ddy = target_derivatives(motion, slot)
    np.testing.assert_allclose(dx, rate(x_d), atol=1e-7)
    np.testing.assert_allclose(dy, rate(y_d), atol=1e-7)
    np.testing.assert_allclose(ddx, second_rate(x_d), atol=1e-4)
    np.testing.assert_allclose(ddy, second_rate(y_d), atol=1e-4)
    # the leader's yaw rate and front-point acceleration agree too
    np.testing.assert_allclose(motion.yaw_rate, rate(q[2]), atol=1e-7)
    speed_along = MODELS[model].front_speed(np.full(q[3].shape, nu), q[3])
    np.testing.assert_allclose(motion.speed_rate, rate(speed_along), atol=1e-6)


@settings(max_examples=15, deadline=None)
@given(
    model=st.sampled_from(list(ModelKind)),
    nu=st.floats(0.3, 3.0),
    omega=st.floats(-0.5, 0.5),
    theta0=angles,
    distance=st.floats(0.5, 3.0),
    bearing=angles,
    stretch=st.floats(-0.4, 0.4),
    turn=st.floats(-0.6, 0.6),
)
def test_target_derivatives_of_a_moving_slot_agree_with_finite_differences(
    model: ModelKind, nu: float, omega: float, theta0: float, distance: float, bearing: float,
    stretch: float, turn: float,
) -> None:
    # The slot moving at constant rates, as during a transition (reshape.py).
    times, q = car_trajectory(model, steady_inputs(nu, omega), (1.0, -2.0, theta0, 0.3), 0.6,
                              1.0)
    moving = Slot(distance + stretch * times, bearing + turn * times, stretch, turn)
    x_d, y_d = target_point(Posture.from_array(q), moving)
    leader = Posture.from_array(q[:, INTERIOR])
    now = Slot(distance + stretch * times[INTERIOR], bearing + turn * times[INTERIOR],
               stretch, turn)
    front_speed = MODELS[model].front_speed(np.full(leader.x.shape, nu), leader.phi)
    motion = LeaderMotion(leader, front_speed, np.full(leader.x.shape, omega), 0.6, model)
    dx, dy, ddx, ddy = target_derivatives(motion, now)
    np.testing.assert_allclose(dx, rate(x_d), atol=1e-7)
    np.testing.assert_allclose(dy, rate(y_d), atol=1e-7)
    np.testing.assert_allclose(ddx, second_rate(x_d), atol=1e-4)
    np.testing.assert_allclose(ddy, second_rate(y_d), atol=1e-4)


@settings(max_examples=300, deadline=None)
@given(p=postures, q=postures)
def test_tracking_error_is_posture_minus_desired_with_wrapped_angles(
    p: Posture, q: Posture
) -> None:
    e = tracking_error(p, q)
    assert math.isclose(float(e.x), float(p.x) - float(q.x), abs_tol=1e-12)
    assert math.isclose(float(e.y), float(p.y) - float(q.y), abs_tol=1e-12)
    for got, a, b in ((e.theta, p.theta, q.theta), (e.phi, p.phi, q.phi)):
        assert -math.pi <= float(got) < math.pi
        assert abs(math.remainder(float(got) - (float(a) - float(b)), 2.0 * math.pi)) < 1e-9
    assert math.isclose(float(position_error(p, q)), math.hypot(float(e.x), float(e.y)),
                        rel_tol=1e-12, abs_tol=1e-12)


def test_tracking_error_sign_convention_on_a_concrete_case() -> None:
    follower = Posture.of(2.0, 1.0, math.radians(179.0), 0.1)
    desired = Posture.of(1.5, 1.25, math.radians(-179.0), 0.3)
    e = tracking_error(follower, desired)
    assert float(e.x) == 0.5
    assert float(e.y) == -0.25
    assert math.isclose(float(e.theta), math.radians(-2.0), abs_tol=1e-12)
    assert math.isclose(float(e.phi), -0.2, abs_tol=1e-12)


def test_eq11_posture_slips_sideways_while_the_leader_turns() -> None:
    # The eq. (11) target copies the leader's heading and steering; its point moves across
    # its own wheel direction (theta_L + phi_L) whenever the leader steers: not feasible.
    wheelbase, slot = 0.5, Slot(1.9, math.radians(45.0))
    for phi_l, expect_slip in ((0.0, False), (0.3, True)):
        leader = Posture.of(0.0, 0.0, 0.2, phi_l)
        motion = leader_motion(leader, 1.0, 0.0, wheelbase)
        dx, dy, _, _ = target_derivatives(motion, slot)
        target = eq11_posture(leader, slot)
        psi = float(target.theta + target.phi)
        lateral = -math.sin(psi) * float(dx) + math.cos(psi) * float(dy)
        assert (abs(lateral) > 0.1) == expect_slip
