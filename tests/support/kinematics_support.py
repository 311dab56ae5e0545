"""What the math tests (tests/fwds_kinematics) share: smooth input signals, fine integration by
scipy's DOP853, finite-difference rates, the chained error system under a law, formation
builders and hypothesis strategies for postures and inputs.

Tests import it as ``tests.support.kinematics_support``: tests/conftest.py puts the
repository root on sys.path, and mypy resolves the same name from the root.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.batch import Formation, LeaderSpec
from fwds_kinematics.chain_error import Xi, xi_rates
from fwds_kinematics.controllers import LAWS, ControllerName, Gains
from fwds_kinematics.controllers.chain_law import ChainTerms
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.leader import Profile
from fwds_kinematics.models import MODELS
from fwds_kinematics.reference import Reference, ReferenceKind
from fwds_kinematics.state import ModelKind, Posture, RobotParams

WHEELBASE = 0.5
"""Wheelbase d (m) of the cars the tests build unless they draw their own."""

STEP = 1e-3
"""Sample spacing (s) of the finely integrated trajectories and their finite differences."""

INTERIOR = slice(2, -2)
"""The samples where :func:`rate` and :func:`second_rate` are defined (two dropped each end)."""


# --- inputs -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class SmoothInputs:
    """Smooth car inputs nu(t) = a + b sin(c t), omega(t) = bias + e cos(f t)."""

    a: float
    b: float
    c: float
    e: float
    f: float
    bias: float = 0.0

    def nu(self, t: FloatArray) -> FloatArray:
        return self.a + self.b * np.sin(self.c * t)

    def omega(self, t: FloatArray) -> FloatArray:
        return self.bias + self.e * np.cos(self.f * t)


def steady_inputs(nu: float, omega: float) -> SmoothInputs:
    """Constant inputs: smooth inputs without swing."""
    return SmoothInputs(nu, 0.0, 0.0, 0.0, 0.0, bias=omega)


def smooth_inputs(
    speed: float,
    swing: float,
    steering: st.SearchStrategy[float],
    steering_bias: st.SearchStrategy[float] | None = None,
) -> st.SearchStrategy[SmoothInputs]:
    """Inputs with nu's mean in [-speed, speed] and its swing in [0, swing], omega's swing drawn
    from `steering` and its bias from `steering_bias` (else none); both frequencies in [0.1, 3]."""
    frequencies = st.floats(0.1, 3.0)
    return st.builds(
        SmoothInputs,
        a=st.floats(-speed, speed),
        b=st.floats(0.0, swing),
        c=frequencies,
        e=steering,
        f=frequencies,
        bias=st.just(0.0) if steering_bias is None else steering_bias,
    )


# --- postures ---------------------------------------------------------------------------------

angles = st.floats(-math.pi, math.pi)


def postures_within(
    reach: float, steering: float, heading: float = math.pi
) -> st.SearchStrategy[Posture]:
    """Postures with x and y in [-reach, reach], theta in [-heading, heading] and phi in
    [-steering, steering]."""
    return st.builds(Posture.of, st.floats(-reach, reach), st.floats(-reach, reach),
                     st.floats(-heading, heading), st.floats(-steering, steering))


# --- fine integration -------------------------------------------------------------------------

Rhs = Callable[[float, FloatArray], list[FloatArray] | FloatArray]
"""The right-hand side q' = rhs(t, q) of an ODE."""


def sample_times(duration: float, step: float = STEP) -> FloatArray:
    """t_k = k step on [0, duration)."""
    return np.asarray(np.arange(0.0, duration, step), dtype=np.float64)


def integrate_finely(
    rhs: Rhs, start: Sequence[float] | FloatArray, times: FloatArray, *, rtol: float = 1e-12,
    atol: float = 1e-12,
) -> FloatArray:
    """States (n, len(times)) of q' = rhs(t, q) from q(0) = start, by DOP853, at `times`."""
    sol = solve_ivp(rhs, (0.0, float(times[-1])), np.asarray(start, dtype=np.float64),
                    method="DOP853", t_eval=times, rtol=rtol, atol=atol)
    assert sol.success
    return np.asarray(sol.y, dtype=np.float64)


def state_after(
    rhs: Rhs, start: Sequence[float] | FloatArray, duration: float, *, rtol: float = 1e-12,
    atol: float = 1e-12,
) -> FloatArray:
    """The state at t = duration of q' = rhs(t, q) from q(0) = start, by DOP853."""
    sol = solve_ivp(rhs, (0.0, duration), np.asarray(start, dtype=np.float64), method="DOP853",
                    rtol=rtol, atol=atol)
    assert sol.success
    return np.asarray(sol.y[:, -1], dtype=np.float64)


def car_rhs(kind: ModelKind, inputs: SmoothInputs, wheelbase: float) -> Rhs:
    """The front-point posture's rate q' = f(q, nu(t), omega(t)) of the car driven by `inputs`."""
    model = MODELS[kind]

    def rhs(t: float, q: FloatArray) -> list[FloatArray]:
        nu, omega = inputs.nu(np.asarray(t)), inputs.omega(np.asarray(t))
        return list(model.derivative(q[2], q[3], nu, omega, wheelbase))

    return rhs


def car_trajectory(
    kind: ModelKind, inputs: SmoothInputs, start: tuple[float, float, float, float],
    wheelbase: float, duration: float, step: float = STEP,
) -> tuple[FloatArray, FloatArray]:
    """Sample times and front-point postures (4, N) of the car driven by `inputs`, integrated to
    near machine precision."""
    times = sample_times(duration, step)
    return times, integrate_finely(car_rhs(kind, inputs, wheelbase), start, times)


# --- finite differences -----------------------------------------------------------------------


def rate(samples: FloatArray, step: float = STEP) -> FloatArray:
    """First derivative along the last axis, by the fourth-order central difference, at the
    INTERIOR samples.

    Fourth order because a second-order difference errs by step^2 |d3q/dt3| / 6: at 1 ms that
    is some 3e-5 on a short car turning at 10 rad/s, past the 1e-5 the model tests allow."""
    f = samples
    fd = (f[..., :-4] - 8.0 * f[..., 1:-3] + 8.0 * f[..., 3:-1] - f[..., 4:]) / (12.0 * step)
    return np.asarray(fd, dtype=np.float64)


def second_rate(samples: FloatArray, step: float = STEP) -> FloatArray:
    """Second derivative along the last axis, by the fourth-order central difference, at the
    INTERIOR samples."""
    f = samples
    fd = (-f[..., :-4] + 16.0 * f[..., 1:-3] - 30.0 * f[..., 2:-2] + 16.0 * f[..., 3:-1]
          - f[..., 4:]) / (12.0 * step**2)
    return np.asarray(fd, dtype=np.float64)


def jacobian_at_zero(
    rates: Callable[[FloatArray], FloatArray], size: int = 4, h: float = 1e-6
) -> FloatArray:
    """Jacobian of x' = rates(x) at x = 0, by central differences of half-width h."""
    jac = np.zeros((size, size))
    for j in range(size):
        e = np.zeros(size)
        e[j] = h
        jac[:, j] = (rates(e) - rates(-e)) / (2.0 * h)
    return jac


# --- chain laws -------------------------------------------------------------------------------

ChainLaw = Callable[[ChainTerms], tuple[FloatArray, FloatArray, BoolArray]]
"""A chain law's ``(u1, u2, guarded)`` from its chain terms, its gains bound."""


def chain_terms_of(
    xi: Sequence[float] | FloatArray, z2: float, u1d: float, u2d: float
) -> ChainTerms:
    return ChainTerms(Xi(*(np.asarray(v) for v in xi)), np.asarray(z2), np.asarray(u1d),
                      np.asarray(u2d))


def closed_loop_rates(
    law: ChainLaw, xi: FloatArray, z2: float, u1d: float, u2d: float
) -> tuple[FloatArray, bool]:
    """xi' of the chained error system, eq. (17), under the law's (u1, u2); and whether the law
    guarded."""
    terms = chain_terms_of(xi, z2, u1d, u2d)
    u1, u2, guarded = law(terms)
    r = xi_rates(terms.xi, terms.z2, u1, u2, terms.u1d, terms.u2d)
    return np.array([float(r.xi1), float(r.xi2), float(r.xi3), float(r.xi4)]), bool(guarded)


def straight_reference_rates(law: ChainLaw, xi: FloatArray, u1d: float) -> FloatArray:
    """xi' under the law about a straight reference (z2_d = u2_d = 0), where the follower's own
    z2 is xi3."""
    rates, _ = closed_loop_rates(law, xi, float(xi[2]), u1d, 0.0)
    return rates


# --- references and formations ----------------------------------------------------------------


def consistent_reference(
    posture: Posture, nu: float, omega: float, wheelbase: float = WHEELBASE
) -> Reference:
    """The reference (posture, nu, omega) with the path-direction rate eq. (4) gives it:
    psi' = nu sin(phi) / d + omega."""
    psi_rate = nu * math.sin(float(posture.phi)) / wheelbase + omega
    return Reference(posture, np.asarray(nu), np.asarray(omega), np.asarray(psi_rate))


def follower_spec(
    controller: ControllerName, slot: Slot, kind: ModelKind = ModelKind.FWDS, *,
    reference: ReferenceKind | None = None, gains: Gains | None = None, label: str = "follower1",
) -> FollowerSpec:
    """A follower car of WHEELBASE at `slot`, run by `controller` with its default gains and
    reference unless told otherwise."""
    law = LAWS[controller]
    return FollowerSpec(label, RobotParams(kind, WHEELBASE), slot,
                        ControllerSpec(controller, law.gains_type() if gains is None else gains,
                                       law.default_reference if reference is None else reference))


def formation_behind(
    profile: Profile, followers: tuple[FollowerSpec, ...], kind: ModelKind = ModelKind.FWDS
) -> Formation:
    """The followers behind a leader car of WHEELBASE driving `profile`."""
    return Formation(LeaderSpec("leader", RobotParams(kind, WHEELBASE), profile), followers)


def leader_motion(
    posture: Posture, nu: float, omega: float, wheelbase: float = WHEELBASE
) -> LeaderMotion:
    """What a leader in `posture` driving (nu, omega) tells its followers."""
    return LeaderMotion(posture, np.asarray(nu), np.asarray(omega), wheelbase)
