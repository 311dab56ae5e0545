"""The backstepping coordinates, eq. (16), and their corrected dynamics, eq. (17)
(chain_error.py): finite differences along trajectories of two chained systems."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.chain_error import Xi, xi_coordinates, xi_rates
from fwds_kinematics.chained import Chain
from tests.support.kinematics_support import INTERIOR, integrate_finely, rate, sample_times


@dataclass(frozen=True)
class Wave:
    """An arbitrary smooth input a + b sin(c t + e)."""

    a: float
    b: float
    c: float
    e: float

    def __call__(self, t: FloatArray) -> FloatArray:
        return self.a + self.b * np.sin(self.c * t + self.e)


waves = st.builds(Wave, st.floats(-2.0, 2.0), st.floats(0.0, 2.0), st.floats(0.1, 4.0),
                  st.floats(-3.0, 3.0))
starts = st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)


def chain_of(z: FloatArray) -> Chain:
    return Chain(z[0], z[1], z[2], z[3])


@settings(max_examples=25, deadline=None)
@given(u1=waves, u2=waves, u1d=waves, u2d=waves, z0=starts, zd0=starts)
def test_xi_rates_match_finite_differences_of_xi_along_chained_trajectories(
    u1: Wave, u2: Wave, u1d: Wave, u2d: Wave, z0: list[float], zd0: list[float]
) -> None:
    def rhs(t: float, s: FloatArray) -> list[FloatArray]:
        a, b, c, e = u1(np.asarray(t)), u2(np.asarray(t)), u1d(np.asarray(t)), u2d(np.asarray(t))
        return [a, b, s[1] * a, s[2] * a, c, e, s[5] * c, s[6] * c]

    times = sample_times(1.0)
    s = integrate_finely(rhs, [*z0, *zd0], times)
    z, z_d = chain_of(s[:4]), chain_of(s[4:])
    xi = xi_coordinates(z, z_d)
    fd = rate(np.stack([xi.xi1, xi.xi2, xi.xi3, xi.xi4]))
    t = times[INTERIOR]
    inner = Xi(xi.xi1[INTERIOR], xi.xi2[INTERIOR], xi.xi3[INTERIOR], xi.xi4[INTERIOR])
    model = xi_rates(inner, z.z2[INTERIOR], u1(t), u2(t), u1d(t), u2d(t))
    expected = np.stack([model.xi1, model.xi2, model.xi3, model.xi4])
    scale = 1.0 + np.abs(expected)
    assert np.max(np.abs(fd - expected) / scale) < 1e-7


def test_xi_vanishes_exactly_when_the_chains_agree() -> None:
    z = Chain(np.asarray(1.0), np.asarray(-0.5), np.asarray(0.3), np.asarray(2.0))
    xi = xi_coordinates(z, z)
    assert (float(xi.xi1), float(xi.xi2), float(xi.xi3), float(xi.xi4)) == (0.0, 0.0, 0.0, 0.0)
    # and the change of coordinates is invertible: a one-component error shows up in xi
    for k in range(4):
        bumped = [1.0, -0.5, 0.3, 2.0]
        bumped[k] += 0.1
        xi = xi_coordinates(z, Chain(*(np.asarray(v) for v in bumped)))
        assert max(abs(float(v)) for v in (xi.xi1, xi.xi2, xi.xi3, xi.xi4)) > 0.09


def test_xi_rates_on_matching_inputs_leave_a_zero_error_at_zero() -> None:
    zero = Xi(np.asarray(0.0), np.asarray(0.0), np.asarray(0.0), np.asarray(0.0))
    r = xi_rates(zero, np.asarray(0.7), np.asarray(1.2), np.asarray(-0.4), np.asarray(1.2),
                 np.asarray(-0.4))
    assert (float(r.xi1), float(r.xi2), float(r.xi3), float(r.xi4)) == (0.0, 0.0, 0.0, 0.0)
