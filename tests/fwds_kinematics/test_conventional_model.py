"""Eq. (2), the conventional rear-drive car, stated for the front point: checked at the rear
axle by finite differences, and its jam condition."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics import conventional_model, fwds_model
from fwds_kinematics.state import ModelKind
from tests.support.kinematics_support import (
    INTERIOR,
    SmoothInputs,
    car_trajectory,
    rate,
    smooth_inputs,
)

JAM = float(np.deg2rad(85.0))

# (nu is the rear axle's speed in eq. (2))
inputs_strategy = smooth_inputs(speed=2.0, swing=1.0, steering=st.floats(-0.3, 0.3))


@settings(max_examples=15, deadline=None)
@given(
    inputs=inputs_strategy,
    theta0=st.floats(-np.pi, np.pi),
    phi0=st.floats(-0.5, 0.5),
    wheelbase=st.floats(0.2, 2.0),
)
def test_front_point_form_agrees_with_eq2_at_the_rear_axle(
    inputs: SmoothInputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    # |phi| <= 0.5 + 0.3 * 2 s = 1.1 rad: well inside the passive wheel's range
    times, q = car_trajectory(ModelKind.CONVENTIONAL, inputs, (-1.0, 0.5, theta0, phi0),
                              wheelbase, 2.0)
    theta, phi = q[2, INTERIOR], q[3, INTERIOR]
    nu = inputs.nu(times[INTERIOR])
    x_r = q[0] - wheelbase * np.cos(q[2])
    y_r = q[1] - wheelbase * np.sin(q[2])
    np.testing.assert_allclose(rate(x_r), nu * np.cos(theta), atol=2e-5)
    np.testing.assert_allclose(rate(y_r), nu * np.sin(theta), atol=2e-5)
    np.testing.assert_allclose(rate(q[2]), nu * np.tan(phi) / wheelbase, atol=2e-5)
    np.testing.assert_allclose(rate(q[3]), inputs.omega(times[INTERIOR]), atol=2e-5)


@settings(max_examples=10, deadline=None)
@given(inputs=inputs_strategy, phi0=st.floats(-0.5, 0.5), wheelbase=st.floats(0.2, 2.0))
def test_passive_front_wheel_rolls_at_rear_speed_over_cos_phi_without_slipping(
    inputs: SmoothInputs, phi0: float, wheelbase: float
) -> None:
    times, q = car_trajectory(ModelKind.CONVENTIONAL, inputs, (0.0, 0.0, 1.0, phi0), wheelbase, 2.0)
    dx, dy = rate(q[0]), rate(q[1])
    psi = q[2, INTERIOR] + q[3, INTERIOR]
    phi = q[3, INTERIOR]
    assert np.max(np.abs(np.sin(psi) * dx - np.cos(psi) * dy)) < 2e-5
    along = np.cos(psi) * dx + np.sin(psi) * dy
    nu = inputs.nu(times[INTERIOR])
    np.testing.assert_allclose(along, nu / np.cos(phi), atol=2e-5)
    np.testing.assert_allclose(conventional_model.front_speed(nu, phi), along, atol=2e-5)


@settings(max_examples=100, deadline=None)
@given(speed=st.floats(-10.0, 10.0), phi=st.floats(-1.5, 1.5))
def test_drive_speed_inverts_front_speed(speed: float, phi: float) -> None:
    v, p = np.asarray(speed), np.asarray(phi)
    back = conventional_model.front_speed(conventional_model.drive_speed(v, p), p)
    assert np.isclose(float(back), speed, rtol=1e-12, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(phi=st.floats(-np.pi / 2, np.pi / 2), nu=st.floats(-5.0, 5.0))
def test_jammed_exactly_where_drive_meets_a_wheel_past_the_jam_angle(phi: float, nu: float) -> None:
    jam = bool(conventional_model.jammed(np.asarray(phi), np.asarray(nu), JAM))
    assert jam == (abs(phi) >= JAM and nu != 0.0)


def test_jammed_past_the_jam_angle_with_drive_and_not_without() -> None:
    past = np.deg2rad([86.0, -86.0, 89.9, -89.9])
    assert np.all(conventional_model.jammed(past, np.full(4, 0.5), JAM))
    assert np.all(conventional_model.jammed(past, np.full(4, -0.5), JAM))
    assert not np.any(conventional_model.jammed(past, np.zeros(4), JAM))
    inside = np.deg2rad([0.0, 45.0, -84.0, 84.9])
    assert not np.any(conventional_model.jammed(inside, np.full(4, 2.0), JAM))


def test_conventional_yaw_rate_diverges_near_ninety_degrees_while_fwds_stays_bounded() -> None:
    wheelbase, nu = 0.5, 1.0
    for degrees, at_least in ((89.0, 100.0), (89.9, 1000.0)):
        phi = np.asarray(np.deg2rad(degrees))
        _, _, conventional_yaw, _ = conventional_model.derivative(
            np.asarray(0.0), phi, np.asarray(nu), np.asarray(0.0), wheelbase)
        _, _, fwds_yaw, _ = fwds_model.derivative(
            np.asarray(0.0), phi, np.asarray(nu), np.asarray(0.0), wheelbase)
        assert float(conventional_yaw) > at_least
        assert float(fwds_yaw) <= nu / wheelbase
