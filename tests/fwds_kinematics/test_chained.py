"""The corrected chained form on the rear axle (chained.py), by finite differences."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fwds_kinematics import conventional_model, fwds_model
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

STEP = 1e-3


@dataclass(frozen=True)
class Inputs:
    a: float
    b: float
    c: float
    e: float
    f: float

    def nu(self, t: FloatArray) -> FloatArray:
        return self.a + self.b * np.sin(self.c * t)

    def omega(self, t: FloatArray) -> FloatArray:
        return self.e * np.cos(self.f * t)


inputs_strategy = st.builds(
    Inputs,
    a=st.floats(-1.5, 1.5),
    b=st.floats(0.0, 0.5),
    c=st.floats(0.1, 3.0),
    e=st.floats(-0.4, 0.4),
    f=st.floats(0.1, 3.0),
)


def trajectory(
    kind: ModelKind, inputs: Inputs, start: tuple[float, float, float, float], wheelbase: float
) -> tuple[FloatArray, FloatArray]:
    model = fwds_model if kind is ModelKind.FWDS else conventional_model

    def rhs(t: float, q: FloatArray) -> list[FloatArray]:
        nu, omega = inputs.nu(np.asarray(t)), inputs.omega(np.asarray(t))
        return list(model.derivative(q[2], q[3], nu, omega, wheelbase))

    times = np.arange(0.0, 1.5, STEP)
    sol = solve_ivp(rhs, (0.0, times[-1]), list(start), method="DOP853", t_eval=times,
                    rtol=1e-12, atol=1e-12)
    assert sol.success
    return np.asarray(times, dtype=np.float64), np.asarray(sol.y, dtype=np.float64)


def rate(samples: FloatArray) -> FloatArray:
    """Fourth-order central difference along the last axis (drops two samples at each end)."""
    f = samples
    fd = (f[..., :-4] - 8.0 * f[..., 1:-3] + 8.0 * f[..., 3:-1] - f[..., 4:]) / (12.0 * STEP)
    return np.asarray(fd, dtype=np.float64)


def chain_derivative_residuals(
    kind: ModelKind, inputs: Inputs, start: tuple[float, float, float, float], wheelbase: float
) -> tuple[FloatArray, FloatArray]:
    """Relative residuals of z' against (u1, u2, z2 u1, z3 u1) at well-conditioned samples,
    and the scale of z' there."""
    times, q = trajectory(kind, inputs, start, wheelbase)
    z = to_chain(Posture.from_array(q), wheelbase)
    zs = np.stack([z.z1, z.z2, z.z3, z.z4])
    fd = rate(zs)
    theta, phi = q[2, 2:-2], q[3, 2:-2]
    nu, omega = inputs.nu(times[2:-2]), inputs.omega(times[2:-2])
    rear = nu * np.cos(phi) if kind is ModelKind.FWDS else nu
    u1, u2 = to_chain_inputs(rear, omega, theta, phi, wheelbase)
    expected = np.stack([u1, u2, zs[1, 2:-2] * u1, zs[2, 2:-2] * u1])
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
    kind: ModelKind, inputs: Inputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    residual, _ = chain_derivative_residuals(kind, inputs, (0.2, 0.1, theta0, phi0),
                                             wheelbase)
    assert residual.shape[1] > 100
    assert np.max(np.abs(residual)) < 1e-7


def test_corrected_chain_derivative_on_a_strongly_steering_fwds_trajectory() -> None:
    # A hand-picked case with all four rates well away from zero
    inputs = Inputs(1.2, 0.3, 2.0, 0.4, 1.5)
    residual, expected = chain_derivative_residuals(ModelKind.FWDS, inputs, (0.0, 0.0, 0.3, 0.4),
                                                    0.5)
    assert np.max(np.abs(expected[1])) > 0.5  # u2 really drives z2
    assert np.max(np.abs(residual)) < 1e-8


postures_in_domain = st.builds(
    Posture.of,
    st.floats(-50.0, 50.0),
    st.floats(-50.0, 50.0),
    st.floats(-1.4, 1.4),
    st.floats(-1.4, 1.4),
)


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
