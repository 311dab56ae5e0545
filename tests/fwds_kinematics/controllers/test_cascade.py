"""The speed-scaled law on the corrected chain (controllers/cascade.py): its linearised poles
and its closed-loop decay."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.controllers.cascade import CascadeGains, chain_inputs, control
from fwds_kinematics.state import Posture
from tests.support.kinematics_support import (
    WHEELBASE,
    chain_terms_of,
    consistent_reference,
    integrate_finely,
    jacobian_at_zero,
    straight_reference_rates,
)


def closed_loop(gains: CascadeGains, xi: FloatArray, u1d: float) -> FloatArray:
    """xi' of the chained error system about a straight reference (z2_d = u2_d = 0), so the
    follower's own z2 is xi3."""
    return straight_reference_rates(partial(chain_inputs, gains), xi, u1d)


def jacobian(gains: CascadeGains, u1d: float) -> FloatArray:
    return jacobian_at_zero(lambda xi: closed_loop(gains, xi, u1d))


@pytest.mark.parametrize("u1d", [0.2, 0.8, -0.5, 5.0])
@pytest.mark.parametrize("gains", [CascadeGains(), CascadeGains(k0=0.5, lam=1.0)])
def test_linearised_loop_has_poles_minus_k0_and_a_triple_minus_lambda_abs_u1d(
    u1d: float, gains: CascadeGains
) -> None:
    jac = jacobian(gains, u1d)
    speed = gains.lam * abs(u1d)
    expected = np.polymul([1.0, gains.k0], np.poly([-speed, -speed, -speed]))
    np.testing.assert_allclose(np.poly(jac), expected, rtol=1e-6, atol=1e-8)
    # the eigenvalues themselves (a triple root is only resolved to about eps^(1/3))
    eig = np.sort_complex(np.linalg.eigvals(jac))
    assert np.all(eig.real < 0.0)
    assert min(abs(e + gains.k0) for e in eig) < 1e-6
    assert sum(abs(e + speed) < 1e-3 * (1.0 + speed) for e in eig) >= 3 - (gains.k0 == speed)


def _simulate(gains: CascadeGains, u1d: float, xi0: list[float], times: FloatArray) -> FloatArray:
    return integrate_finely(lambda t, xi: closed_loop(gains, xi, u1d), xi0, times, atol=1e-30)


@pytest.mark.parametrize("u1d", [0.25, 0.5, -0.5])
def test_lateral_error_decays_at_lambda_abs_u1d_per_second_near_zero(u1d: float) -> None:
    gains = CascadeGains()
    rate = gains.lam * abs(u1d)
    times = np.linspace(0.0, 40.0 / rate, 2001)
    xi = _simulate(gains, u1d, [1e-3, -2e-3, 1e-3, 0.0], times)
    norm = np.linalg.norm(xi[:3], axis=0)
    # a triple pole: |xi| ~ t^2 exp(-rate t), so log(|xi| / t^2) falls at `rate`
    late = times > 10.0 / rate
    slope = np.polyfit(times[late], np.log(norm[late]) - 2.0 * np.log(times[late]), 1)[0]
    assert math.isclose(-slope, rate, rel_tol=0.05)


def test_lateral_error_depends_on_distance_travelled_not_on_time() -> None:
    # With xi4 = 0 the lateral chain is exactly xi' = |u1d| F(xi) (nonlinear terms included):
    # doubling the reference speed halves the time for the same path.
    gains = CascadeGains()
    start = [0.2, -0.1, 0.3, 0.0]
    slow = _simulate(gains, 0.5, start, np.linspace(0.0, 8.0, 81))
    fast = _simulate(gains, 1.0, start, np.linspace(0.0, 4.0, 81))
    np.testing.assert_allclose(slow, fast, atol=1e-9)
    assert np.max(np.abs(slow[:, -1])) < 0.05 * np.max(np.abs(start))


def test_along_track_error_decays_at_k0_per_second() -> None:
    gains = CascadeGains(k0=1.3)
    times = np.linspace(0.0, 5.0, 51)
    xi = _simulate(gains, 0.7, [0.0, 0.0, 0.0, 0.4], times)
    np.testing.assert_allclose(xi[3], 0.4 * np.exp(-1.3 * times), rtol=1e-8)


@settings(max_examples=200, deadline=None)
@given(
    xi=st.lists(st.floats(-2.0, 2.0), min_size=4, max_size=4),
    z2=st.floats(-5.0, 5.0),
    u1d=st.floats(-3.0, 3.0),
    u2d=st.floats(-3.0, 3.0),
)
def test_cascade_never_guards_and_is_always_finite(
    xi: list[float], z2: float, u1d: float, u2d: float
) -> None:
    u1, u2, guarded = chain_inputs(CascadeGains(), chain_terms_of(xi, z2, u1d, u2d))
    assert not bool(guarded)
    assert math.isfinite(float(u1))
    assert math.isfinite(float(u2))


def test_zero_error_gives_the_reference_inputs_back() -> None:
    posture = Posture.of(-3.0, 2.0, -0.6, -0.4)
    out = control(CascadeGains(), posture, consistent_reference(posture, 2.5, -0.3), WHEELBASE)
    assert math.isclose(float(out.front_speed), 2.5, rel_tol=1e-12)
    assert math.isclose(float(out.omega), -0.3, rel_tol=1e-12)
    assert not bool(out.guarded)
