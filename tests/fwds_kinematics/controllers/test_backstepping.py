"""Backstepping on the corrected chain, eqs. (20) and (22) (controllers/backstepping.py)."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.controllers.backstepping import BacksteppingGains, chain_inputs, control
from fwds_kinematics.state import Posture
from tests.support.kinematics_support import (
    WHEELBASE,
    chain_terms_of,
    closed_loop_rates,
    consistent_reference,
    integrate_finely,
    jacobian_at_zero,
    straight_reference_rates,
)

small = st.floats(-1.0, 1.0)


def lyapunov(xi: FloatArray) -> float:
    """V = (xi1^2 + xi2^2 + (xi1 + xi3)^2 + xi4^2) / 2."""
    return 0.5 * float(xi[0] ** 2 + xi[1] ** 2 + (xi[0] + xi[2]) ** 2 + xi[3] ** 2)


@settings(max_examples=500, deadline=None)
@given(
    xi1=small, xi2=small, xi3=small, xi4=small,
    z2=st.floats(-2.0, 2.0), u1d=st.floats(-3.0, 3.0), u2d=st.floats(-3.0, 3.0),
    k1=st.floats(0.1, 5.0), k2=st.floats(0.1, 5.0),
)
def test_lyapunov_derivative_is_minus_k1_xi1_plus_xi3_squared_minus_k2_xi4_squared(
    xi1: float, xi2: float, xi3: float, xi4: float, z2: float, u1d: float, u2d: float,
    k1: float, k2: float,
) -> None:
    gains = BacksteppingGains(k1=k1, k2=k2)
    assume(1.0 - 2.0 * xi1 * z2 - z2 * xi3 > gains.min_denominator + 1e-6)
    xi = np.array([xi1, xi2, xi3, xi4])
    rates, guarded = closed_loop_rates(partial(chain_inputs, gains), xi, z2, u1d, u2d)
    assert not guarded
    # V is quadratic, so a central difference along the flow is its exact derivative
    h = 1e-3
    v_dot = (lyapunov(xi + h * rates) - lyapunov(xi - h * rates)) / (2.0 * h)
    expected = -k1 * (xi1 + xi3) ** 2 - k2 * xi4**2
    assert math.isclose(v_dot, expected, rel_tol=1e-6, abs_tol=1e-9 * (1.0 + float(
        np.max(np.abs(rates)))))


@settings(max_examples=300, deadline=None)
@given(
    xi1=small, xi2=small, xi3=small, xi4=small,
    z2=st.floats(-5.0, 5.0), u1d=st.floats(-3.0, 3.0), u2d=st.floats(-3.0, 3.0),
)
def test_the_guard_floors_the_denominator_of_eq22_and_flags_it(
    xi1: float, xi2: float, xi3: float, xi4: float, z2: float, u1d: float, u2d: float
) -> None:
    gains = BacksteppingGains()
    denominator = 1.0 - 2.0 * xi1 * z2 - z2 * xi3
    assume(abs(denominator - gains.min_denominator) > 1e-9)
    u1, u2, guarded = chain_inputs(gains, chain_terms_of([xi1, xi2, xi3, xi4], z2, u1d, u2d))
    assert bool(guarded) == (denominator < gains.min_denominator)
    assert math.isfinite(float(u1))
    numerator = float(u2) * xi2 - gains.k2 * xi4
    # the speed correction never exceeds what the floor allows
    assert abs(float(u1) - u1d) <= abs(numerator) / gains.min_denominator * (1 + 1e-12) + 1e-12


def test_the_guard_keeps_u1_finite_at_a_zero_denominator() -> None:
    gains = BacksteppingGains()
    # 1 - 2 * 0.25 * 2 - 2 * 0 = 0
    u1, _, guarded = chain_inputs(gains, chain_terms_of([0.25, 0.3, 0.0, 0.1], 2.0, 1.0, 0.0))
    assert bool(guarded)
    assert math.isfinite(float(u1))


def test_lyapunov_function_never_grows_along_the_closed_loop() -> None:
    gains = BacksteppingGains()
    u1d = 0.8

    def rhs(t: float, xi: FloatArray) -> FloatArray:
        return straight_reference_rates(partial(chain_inputs, gains), xi, u1d)

    xi = integrate_finely(rhs, [0.05, -0.04, 0.03, 0.02], np.linspace(0.0, 40.0, 401),
                          rtol=1e-11, atol=1e-13)
    v = np.array([lyapunov(xi[:, k]) for k in range(xi.shape[1])])
    assert np.all(np.diff(v) <= 1e-12)
    assert v[-1] < 0.1 * v[0]


def linearised_polynomial(gains: BacksteppingGains, u1d: float) -> FloatArray:
    """Characteristic polynomial of the numerically linearised closed loop at xi = 0, about a
    straight reference."""
    law = partial(chain_inputs, gains)
    jac = jacobian_at_zero(lambda xi: straight_reference_rates(law, xi, u1d))
    return np.asarray(np.poly(jac), dtype=np.float64)


@pytest.mark.parametrize("u1d", [0.2, 0.8, -0.5, 3.0])
def test_linearised_loop_is_s_plus_k2_times_the_cubic_of_math_md(u1d: float) -> None:
    gains = BacksteppingGains()
    k1, k2, a = gains.k1, gains.k2, u1d
    cubic = np.array([1.0, k1, 2.0 * a * a, k1 * a * a])
    np.testing.assert_allclose(linearised_polynomial(gains, u1d),
                               np.polymul([1.0, k2], cubic), rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(("u1d", "slowest"), [(0.2, 0.0087), (0.8, 0.137)])
def test_slowest_decay_of_the_linearised_loop_matches_math_md(u1d: float, slowest: float) -> None:
    roots = np.roots(linearised_polynomial(BacksteppingGains(), u1d))
    assert np.all(roots.real < 0.0)
    assert math.isclose(float(np.min(-roots.real)), slowest, rel_tol=0.02)


def test_zero_error_gives_the_reference_inputs_back() -> None:
    posture = Posture.of(1.0, -2.0, 0.4, 0.3)
    out = control(BacksteppingGains(), posture, consistent_reference(posture, 1.5, 0.2), WHEELBASE)
    assert math.isclose(float(out.front_speed), 1.5, rel_tol=1e-12)
    assert math.isclose(float(out.omega), 0.2, rel_tol=1e-12, abs_tol=1e-12)
    assert not bool(out.guarded)
