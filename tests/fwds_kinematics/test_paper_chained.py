"""The paper's eqs. (7)-(8) (paper_chained.py) are not a chained form: shown by finite
differences along FWDS trajectories."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.paper_chained import to_paper_chain, to_paper_chain_inputs
from fwds_kinematics.state import ModelKind, Posture
from tests.support.kinematics_support import (
    INTERIOR,
    SmoothInputs,
    car_trajectory,
    rate,
    smooth_inputs,
)

# omega(t) = e + 0.1 cos(f t) with |e| >= 0.2: the steering always turns
inputs_strategy = smooth_inputs(
    speed=1.5,
    swing=0.5,
    steering=st.just(0.1),
    steering_bias=st.one_of(st.floats(-0.5, -0.2), st.floats(0.2, 0.5)),
)

given_near_straight_starts = given(
    inputs=inputs_strategy,
    theta0=st.floats(-0.3, 0.3),
    phi0=st.floats(-0.3, 0.3),
    wheelbase=st.floats(0.5, 2.0),
)


@dataclass(frozen=True)
class Along:
    """Finite-difference rates of the paper's z and its claimed right-hand sides."""

    fd: FloatArray
    z: FloatArray
    u1: FloatArray
    u2: FloatArray
    omega: FloatArray
    psi: FloatArray


def along_trajectory(
    inputs: SmoothInputs, theta0: float, phi0: float, wheelbase: float
) -> Along:
    times, q = car_trajectory(ModelKind.FWDS, inputs, (0.0, 0.0, theta0, phi0), wheelbase, 1.0)
    z = to_paper_chain(Posture.from_array(q), wheelbase)
    zs = np.stack([z.z1, z.z2, z.z3, z.z4])
    theta, phi = q[2, INTERIOR], q[3, INTERIOR]
    nu, omega = inputs.nu(times[INTERIOR]), inputs.omega(times[INTERIOR])
    u1, u2 = to_paper_chain_inputs(nu, omega, theta, phi, wheelbase)
    psi = theta + phi
    ok = np.abs(np.cos(psi)) > 0.6
    return Along(rate(zs)[:, ok], zs[:, INTERIOR][:, ok], u1[ok], u2[ok], omega[ok], psi[ok])


@settings(max_examples=12, deadline=None)
@given_near_straight_starts
def test_paper_z3_rate_is_not_z2_u1_but_misses_omega_sec_squared_psi(
    inputs: SmoothInputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    a = along_trajectory(inputs, theta0, phi0, wheelbase)
    assert a.fd.shape[1] > 100
    residual = a.fd[2] - a.z[1] * a.u1
    # z3 = tan(psi) depends on phi directly: not a chained form
    assert np.min(np.abs(residual)) > 0.09
    np.testing.assert_allclose(residual, a.omega / np.cos(a.psi) ** 2, rtol=1e-7, atol=1e-7)


@settings(max_examples=12, deadline=None)
@given_near_straight_starts
def test_eq8_u2_is_the_true_derivative_of_the_paper_z2(
    inputs: SmoothInputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    a = along_trajectory(inputs, theta0, phi0, wheelbase)
    np.testing.assert_allclose(a.fd[1], a.u2, rtol=1e-7, atol=1e-7)
    # and the two outer lines of eq. (10) do hold for it
    np.testing.assert_allclose(a.fd[0], a.u1, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(a.fd[3], a.z[2] * a.u1, rtol=1e-7, atol=1e-7)


def test_paper_chain_fails_even_at_constant_steering_rate_on_a_straight_start() -> None:
    # phi' = omega != 0 with theta = phi = 0: z2 = 0 so the chain claims z3' = 0,
    # yet tan(psi) starts to grow at omega.
    a = along_trajectory(SmoothInputs(1.0, 0.0, 1.0, 0.1, 1.0, bias=0.3), 0.0, 0.0, 0.5)
    assert abs(float(a.z[1, 0])) < 1e-2
    assert abs(float(a.fd[2, 0]) - 0.4) < 1e-2
