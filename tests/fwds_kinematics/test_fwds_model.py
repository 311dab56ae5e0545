"""Eq. (4), the FWDS car: checked by finite differences of finely integrated trajectories."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics import fwds_model
from fwds_kinematics.state import ModelKind
from tests.support.kinematics_support import (
    INTERIOR,
    SmoothInputs,
    car_trajectory,
    rate,
    smooth_inputs,
)

inputs_strategy = smooth_inputs(speed=2.0, swing=1.0, steering=st.floats(-1.5, 1.5))
given_drives_from_any_posture = given(
    inputs=inputs_strategy,
    theta0=st.floats(-np.pi, np.pi),
    phi0=st.floats(-1.5, 1.5),
    wheelbase=st.floats(0.2, 2.0),
)


@settings(max_examples=15, deadline=None)
@given_drives_from_any_posture
def test_front_point_velocity_satisfies_the_rolling_constraint_of_eq3(
    inputs: SmoothInputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    times, q = car_trajectory(ModelKind.FWDS, inputs, (0.3, -0.2, theta0, phi0), wheelbase, 2.0)
    dx, dy = rate(q[0]), rate(q[1])
    psi = q[2, INTERIOR] + q[3, INTERIOR]
    residual = np.sin(psi) * dx - np.cos(psi) * dy
    assert np.max(np.abs(residual)) < 1e-5
    # and the front point rolls at the wheel's own speed, along +psi when nu > 0
    nu = inputs.nu(times[INTERIOR])
    along = np.cos(psi) * dx + np.sin(psi) * dy
    np.testing.assert_allclose(along, nu, atol=1e-5)


@settings(max_examples=15, deadline=None)
@given_drives_from_any_posture
def test_rear_axle_moves_like_a_conventional_car_with_speed_nu_cos_phi(
    inputs: SmoothInputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    times, q = car_trajectory(ModelKind.FWDS, inputs, (1.0, 2.0, theta0, phi0), wheelbase, 2.0)
    theta, phi = q[2, INTERIOR], q[3, INTERIOR]
    x_r = q[0] - wheelbase * np.cos(q[2])
    y_r = q[1] - wheelbase * np.sin(q[2])
    rear_speed = inputs.nu(times[INTERIOR]) * np.cos(phi)
    np.testing.assert_allclose(rate(x_r), rear_speed * np.cos(theta), atol=1e-5)
    np.testing.assert_allclose(rate(y_r), rear_speed * np.sin(theta), atol=1e-5)
    # eq. (2)'s yaw rate with the rear speed, wherever tan(phi) is finite
    regular = np.abs(np.cos(phi)) > 0.2
    conventional_yaw = rear_speed * np.tan(phi) / wheelbase
    np.testing.assert_allclose(rate(q[2])[regular], conventional_yaw[regular], atol=1e-5)


@settings(max_examples=10, deadline=None)
@given(inputs=inputs_strategy, phi0=st.floats(-1.5, 1.5), wheelbase=st.floats(0.2, 2.0))
def test_front_and_rear_points_move_as_one_rigid_body(
    inputs: SmoothInputs, phi0: float, wheelbase: float
) -> None:
    _, q = car_trajectory(ModelKind.FWDS, inputs, (0.0, 0.0, 0.4, phi0), wheelbase, 1.5)
    x_r = q[0] - wheelbase * np.cos(q[2])
    y_r = q[1] - wheelbase * np.sin(q[2])
    theta = q[2, INTERIOR]
    yaw = rate(q[2])
    # v_front - v_rear = yaw * d * (-sin theta, cos theta)
    np.testing.assert_allclose(rate(q[0]) - rate(x_r), -yaw * wheelbase * np.sin(theta),
                               atol=1e-5)
    np.testing.assert_allclose(rate(q[1]) - rate(y_r), yaw * wheelbase * np.cos(theta),
                               atol=1e-5)
    # the rear axle never slips sideways
    lateral = np.sin(theta) * rate(x_r) - np.cos(theta) * rate(y_r)
    assert np.max(np.abs(lateral)) < 1e-5


@settings(max_examples=200, deadline=None)
@given(
    phi=st.floats(-2.0 * np.pi, 2.0 * np.pi),
    nu=st.floats(-10.0, 10.0),
    wheelbase=st.floats(0.05, 5.0),
)
def test_yaw_rate_never_exceeds_speed_over_wheelbase_at_any_steering_angle(
    phi: float, nu: float, wheelbase: float
) -> None:
    _, _, yaw, _ = fwds_model.derivative(np.asarray(0.3), np.asarray(phi), np.asarray(nu),
                                         np.asarray(0.0), wheelbase)
    assert abs(float(yaw)) <= abs(nu) / wheelbase * (1.0 + 1e-12)


def test_yaw_rate_bound_is_reached_pivoting_at_ninety_degrees() -> None:
    nu, wheelbase = 1.7, 0.5
    phi = np.linspace(-np.pi / 2, np.pi / 2, 2001)
    _, _, yaw, _ = fwds_model.derivative(np.zeros_like(phi), phi, np.full_like(phi, nu),
                                         np.zeros_like(phi), wheelbase)
    assert np.isclose(float(np.max(np.abs(yaw))), nu / wheelbase)
    assert np.all(np.isfinite(yaw))
    # pivoting: the front point moves perpendicular to the body at phi = 90 deg
    dx, dy, _, _ = fwds_model.derivative(np.asarray(0.0), np.asarray(np.pi / 2), np.asarray(nu),
                                         np.asarray(0.0), wheelbase)
    assert abs(float(dx)) < 1e-12
    assert np.isclose(float(dy), nu)


@settings(max_examples=100, deadline=None)
@given(speed=st.floats(-10.0, 10.0), phi=st.floats(-np.pi, np.pi))
def test_drive_speed_inverts_front_speed(speed: float, phi: float) -> None:
    v, p = np.asarray(speed), np.asarray(phi)
    assert np.isclose(float(fwds_model.front_speed(fwds_model.drive_speed(v, p), p)), speed)
