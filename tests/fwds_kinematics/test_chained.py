"""The corrected chained form on the rear axle (chained.py), by finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.chained import (
    Chain,
    from_chain,
    from_chain_inputs,
    regularity,
    to_chain,
    to_chain_inputs,
)
from fwds_kinematics.state import ModelKind, Posture
from tests.support.kinematics_support import (
    INTERIOR,
    SmoothInputs,
    car_trajectory,
    postures_within,
    rate,
    smooth_inputs,
)

inputs_strategy = smooth_inputs(speed=1.5, swing=0.5, steering=st.floats(-0.4, 0.4))


def chain_derivative_residuals(
    kind: ModelKind, inputs: SmoothInputs, start: tuple[float, float, float, float],
    wheelbase: float,
) -> tuple[FloatArray, FloatArray]:
    """Relative residuals of z' against (u1, u2, z2 u1, z3 u1) at well-conditioned samples,
    and the scale of z' there."""
    times, q = car_trajectory(kind, inputs, start, wheelbase, 1.5)
    z = to_chain(Posture.from_array(q), wheelbase)
    zs = np.stack([z.z1, z.z2, z.z3, z.z4])
    fd = rate(zs)
    theta, phi = q[2, INTERIOR], q[3, INTERIOR]
    nu, omega = inputs.nu(times[INTERIOR]), inputs.omega(times[INTERIOR])
    rear = nu * np.cos(phi) if kind is ModelKind.FWDS else nu
    u1, u2 = to_chain_inputs(rear, omega, theta, phi, wheelbase)
    expected = np.stack([u1, u2, zs[1, INTERIOR] * u1, zs[2, INTERIOR] * u1])
    ok = regularity(theta, phi) > 0.6
    scale = 1.0 + np.abs(expected[:, ok])
    return (fd[:, ok] - expected[:, ok]) / scale, expected[:, ok]


@pytest.mark.parametrize("kind", list(ModelKind))
@settings(max_examples=12, deadline=None)
@given(
    inputs=inputs_strategy,
    theta0=st.floats(-0.5, 0.5),
    phi0=st.floats(-0.5, 0.5),
    wheelbase=st.floats(0.5, 2.0),
)
def test_corrected_chain_derivative_equals_chained_form_along_car_trajectories(
    kind: ModelKind, inputs: SmoothInputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    residual, _ = chain_derivative_residuals(kind, inputs, (0.2, 0.1, theta0, phi0),
                                             wheelbase)
    assert residual.shape[1] > 100
    assert np.max(np.abs(residual)) < 1e-7


def test_corrected_chain_derivative_on_a_strongly_steering_fwds_trajectory() -> None:
    # A hand-picked case with all four rates well away from zero
    inputs = SmoothInputs(1.2, 0.3, 2.0, 0.4, 1.5)
    residual, expected = chain_derivative_residuals(ModelKind.FWDS, inputs, (0.0, 0.0, 0.3, 0.4),
                                                    0.5)
    assert np.max(np.abs(expected[1])) > 0.5  # u2 really drives z2
    assert np.max(np.abs(residual)) < 1e-8


postures_in_domain = postures_within(reach=50.0, steering=1.4, heading=1.4)


@settings(max_examples=300, deadline=None)
@given(posture=postures_in_domain, wheelbase=st.floats(0.1, 3.0))
def test_from_chain_inverts_to_chain_inside_the_domain(posture: Posture, wheelbase: float) -> None:
    back = from_chain(to_chain(posture, wheelbase), wheelbase)
    np.testing.assert_allclose(back.as_array(), posture.as_array(), rtol=1e-9, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(
    z1=st.floats(-50.0, 50.0),
    z2=st.floats(-20.0, 20.0),
    z3=st.floats(-5.0, 5.0),
    z4=st.floats(-50.0, 50.0),
    wheelbase=st.floats(0.1, 3.0),
)
def test_to_chain_inverts_from_chain(
    z1: float, z2: float, z3: float, z4: float, wheelbase: float
) -> None:
    z = Chain(np.asarray(z1), np.asarray(z2), np.asarray(z3), np.asarray(z4))
    back = to_chain(from_chain(z, wheelbase), wheelbase)
    for got, want in ((back.z1, z1), (back.z2, z2), (back.z3, z3), (back.z4, z4)):
        assert np.isclose(float(got), want, rtol=1e-9, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(
    rear=st.floats(-5.0, 5.0),
    omega=st.floats(-5.0, 5.0),
    theta=st.floats(-1.4, 1.4),
    phi=st.floats(-1.4, 1.4),
    wheelbase=st.floats(0.1, 3.0),
)
def test_from_chain_inputs_inverts_to_chain_inputs(
    rear: float, omega: float, theta: float, phi: float, wheelbase: float
) -> None:
    th, ph = np.asarray(theta), np.asarray(phi)
    u1, u2 = to_chain_inputs(np.asarray(rear), np.asarray(omega), th, ph, wheelbase)
    rear_back, omega_back = from_chain_inputs(u1, u2, th, ph, wheelbase)
    assert np.isclose(float(rear_back), rear, rtol=1e-8, atol=1e-8)
    assert np.isclose(float(omega_back), omega, rtol=1e-8, atol=1e-8)


@settings(max_examples=300, deadline=None)
@given(
    u1=st.floats(-5.0, 5.0),
    u2=st.floats(-5.0, 5.0),
    theta=st.floats(-1.4, 1.4),
    phi=st.floats(-1.4, 1.4),
    wheelbase=st.floats(0.1, 3.0),
)
def test_to_chain_inputs_inverts_from_chain_inputs(
    u1: float, u2: float, theta: float, phi: float, wheelbase: float
) -> None:
    th, ph = np.asarray(theta), np.asarray(phi)
    rear, omega = from_chain_inputs(np.asarray(u1), np.asarray(u2), th, ph, wheelbase)
    u1_back, u2_back = to_chain_inputs(rear, omega, th, ph, wheelbase)
    scale = 1.0 + abs(u2)
    assert np.isclose(float(u1_back), u1, rtol=1e-9, atol=1e-9)
    assert abs(float(u2_back) - u2) < 1e-8 * scale / float(np.cos(theta)) ** 4


@settings(max_examples=200, deadline=None)
@given(theta=st.floats(-1.5, 1.5), phi=st.floats(-1.5, 1.5))
def test_regularity_is_positive_inside_the_domain(theta: float, phi: float) -> None:
    r = float(regularity(np.asarray(theta), np.asarray(phi)))
    assert 0.0 < r <= 1.0


def test_regularity_vanishes_as_theta_or_phi_approaches_ninety_degrees() -> None:
    gaps = np.array([1e-1, 1e-2, 1e-3, 1e-5])
    near = np.pi / 2 - gaps
    for theta, phi in ((near, np.zeros(4)), (np.zeros(4), -near), (near, 0.3 + 0 * near)):
        r = regularity(theta, phi)
        assert np.all(np.diff(r) < 0.0)
        assert float(r[-1]) < 1e-4
    assert float(regularity(np.asarray(0.0), np.asarray(0.0))) == 1.0


def test_the_inverse_input_map_degenerates_where_regularity_vanishes() -> None:
    # Regularity is the right indicator: the speed needed for a unit u1 grows like its inverse.
    wheelbase = 0.5
    for gap in (1e-1, 1e-2, 1e-3):
        theta = np.asarray(np.pi / 2 - gap)
        rear, _ = from_chain_inputs(np.asarray(1.0), np.asarray(0.0), theta, np.asarray(0.0),
                                    wheelbase)
        r = float(regularity(theta, np.asarray(0.0)))
        assert np.isclose(float(rear) * r, 1.0, rtol=1e-6)
