"""The paper's eqs. (7)-(8) (paper_chained.py) are not a chained form: shown by finite
differences along FWDS trajectories."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fwds_kinematics import fwds_model
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.paper_chained import to_paper_chain, to_paper_chain_inputs
from fwds_kinematics.state import Posture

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
        return self.e + 0.1 * np.cos(self.f * t)


inputs_strategy = st.builds(
    Inputs,
    a=st.floats(-1.5, 1.5),
    b=st.floats(0.0, 0.5),
    c=st.floats(0.1, 3.0),
    e=st.one_of(st.floats(-0.5, -0.2), st.floats(0.2, 0.5)),
    f=st.floats(0.1, 3.0),
)


def rate(samples: FloatArray) -> FloatArray:
    """Fourth-order central difference along the last axis (drops two samples at each end)."""
    f = samples
    fd = (f[..., :-4] - 8.0 * f[..., 1:-3] + 8.0 * f[..., 3:-1] - f[..., 4:]) / (12.0 * STEP)
    return np.asarray(fd, dtype=np.float64)


@dataclass(frozen=True)
class Along:
    """Finite-difference rates of the paper's z and its claimed right-hand sides."""

    fd: FloatArray
    z: FloatArray
    u1: FloatArray
    u2: FloatArray
    omega: FloatArray
    psi: FloatArray


def along_trajectory(inputs: Inputs, theta0: float, phi0: float, wheelbase: float) -> Along:
    def rhs(t: float, q: FloatArray) -> list[FloatArray]:
        nu, omega = inputs.nu(np.asarray(t)), inputs.omega(np.asarray(t))
        return list(fwds_model.derivative(q[2], q[3], nu, omega, wheelbase))

    times = np.arange(0.0, 1.0, STEP)
    sol = solve_ivp(rhs, (0.0, times[-1]), [0.0, 0.0, theta0, phi0], method="DOP853",
                    t_eval=times, rtol=1e-12, atol=1e-12)
    q = np.asarray(sol.y, dtype=np.float64)
    z = to_paper_chain(Posture.from_array(q), wheelbase)
    zs = np.stack([z.z1, z.z2, z.z3, z.z4])
    theta, phi = q[2, 2:-2], q[3, 2:-2]
    nu, omega = inputs.nu(times[2:-2]), inputs.omega(times[2:-2])
    u1, u2 = to_paper_chain_inputs(nu, omega, theta, phi, wheelbase)
    psi = theta + phi
    ok = np.abs(np.cos(psi)) > 0.6
    return Along(rate(zs)[:, ok], zs[:, 2:-2][:, ok], u1[ok], u2[ok], omega[ok], psi[ok])


@settings(max_examples=12, deadline=None)
@given(
    inputs=inputs_strategy,
    theta0=st.floats(-0.3, 0.3),
    phi0=st.floats(-0.3, 0.3),
    wheelbase=st.floats(0.5, 2.0),
)
def test_paper_z3_rate_is_not_z2_u1_but_misses_omega_sec_squared_psi(
    inputs: Inputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    a = along_trajectory(inputs, theta0, phi0, wheelbase)
    assert a.fd.shape[1] > 100
    residual = a.fd[2] - a.z[1] * a.u1
    # z3 = tan(psi) depends on phi directly: not a chained form
    assert np.min(np.abs(residual)) > 0.09
    np.testing.assert_allclose(residual, a.omega / np.cos(a.psi) ** 2, rtol=1e-7, atol=1e-7)


@settings(max_examples=12, deadline=None)
@given(
    inputs=inputs_strategy,
    theta0=st.floats(-0.3, 0.3),
    phi0=st.floats(-0.3, 0.3),
    wheelbase=st.floats(0.5, 2.0),
)
def test_eq8_u2_is_the_true_derivative_of_the_paper_z2(
    inputs: Inputs, theta0: float, phi0: float, wheelbase: float
) -> None:
    a = along_trajectory(inputs, theta0, phi0, wheelbase)
    np.testing.assert_allclose(a.fd[1], a.u2, rtol=1e-7, atol=1e-7)
    # and the two outer lines of eq. (10) do hold for it
    np.testing.assert_allclose(a.fd[0], a.u1, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(a.fd[3], a.z[2] * a.u1, rtol=1e-7, atol=1e-7)


def test_paper_chain_fails_even_at_constant_steering_rate_on_a_straight_start() -> None:
    # phi' = omega != 0 with theta = phi = 0: z2 = 0 so the chain claims z3' = 0,
    # yet tan(psi) starts to grow at omega.
    a = along_trajectory(Inputs(1.0, 0.0, 1.0, 0.3, 1.0), 0.0, 0.0, 0.5)
    assert abs(float(a.z[1, 0])) < 1e-2
    assert abs(float(a.fd[2, 0]) - 0.4) < 1e-2
