"""Compiled car kinematics: eq. (4) (FWDS), eq. (2) at the front point (conventional, with the
jam), the actuator limits and one RK4 step with zero-order-hold inputs.

Scalar numba kernels: the models' equations are their modules' own ``derivative``
(:mod:`fwds_kinematics.fwds_model`, :mod:`fwds_kinematics.conventional_model`), compiled; the
limits, the jam and the RK4 step written operation for operation like
:mod:`fwds_kinematics.integrate`, so that they round as the numpy path does. A car is described
by a flat float64 array ``car``:

    car = (model, d, max_speed, max_steer_rate, max_steer, jam_angle)

with ``model`` 0 for FWDS and 1 for conventional, ``d`` the wheelbase (m), speeds in m/s,
angles in rad and rates in rad/s. A posture is ``(x, y, theta, phi)`` (m, m, rad, rad).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import cast

from fwds_kinematics import conventional_model, fwds_model
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.both_engines import square
from fwds_kinematics.compiled.jit import kernel

FWDS = 0
CONVENTIONAL = 1
MODEL, WHEELBASE, MAX_SPEED, MAX_STEER_RATE, MAX_STEER, JAM_ANGLE = range(6)
CAR_FIELDS = 6

TWO_PI = 2.0 * math.pi


@kernel
def wrap(angle: float) -> float:
    """Wrap an angle (rad) to [-pi, pi), with numpy's floored modulo (Python's ``%``)."""
    return (angle + math.pi) % TWO_PI - math.pi


@kernel
def circular_mean(a: float, b: float) -> float:
    """The bisector (rad) of the shorter arc between ``a`` and ``b``."""
    return wrap(a + 0.5 * wrap(b - a))


@kernel
def clip(value: float, low: float, high: float) -> float:
    """``np.clip``: ``minimum(maximum(value, low), high)``, NaN kept."""
    if value < low:
        value = low
    if value > high:
        value = high
    return value


@kernel
def is_finite(value: float) -> bool:
    """``np.isfinite`` of one float."""
    return not (math.isinf(value) or math.isnan(value))


@kernel
def saturate(nu: float, omega: float, phi: float, car: FloatArray, dt: float
             ) -> tuple[float, float, bool]:
    """The actuator limits of :func:`fwds_kinematics.integrate.saturate`: ``(nu, omega, cut)``."""
    finite = is_finite(nu) and is_finite(omega)
    nu_in = nu if finite else 0.0
    omega_in = omega if finite else 0.0
    max_speed, max_steer = car[MAX_SPEED], car[MAX_STEER]
    nu_out = clip(nu_in, -max_speed, max_speed)
    omega_out = clip(omega_in, (-max_steer - phi) / dt, (max_steer - phi) / dt)
    omega_out = clip(omega_out, -car[MAX_STEER_RATE], car[MAX_STEER_RATE])
    cut = (nu_out != nu_in) or (abs(omega_out - omega_in) > 1e-12) or not finite
    return nu_out, omega_out, cut


@kernel
def jammed(car: FloatArray, phi: float, nu: float) -> bool:
    """A conventional car jams under drive past its jam angle; an FWDS car never does."""
    if car[MODEL] != CONVENTIONAL:
        return False
    return abs(phi) >= car[JAM_ANGLE] and nu != 0.0


@kernel
def front_speed(car: FloatArray, nu: float, phi: float) -> float:
    """Front-point speed (m/s) for drive ``nu``: ``nu`` (FWDS), ``nu / cos phi`` (eq. 2)."""
    if car[MODEL] == CONVENTIONAL:
        return nu / math.cos(phi)
    return nu


@kernel
def drive_speed(car: FloatArray, speed: float, phi: float) -> float:
    """Inverse of :func:`front_speed`."""
    if car[MODEL] == CONVENTIONAL:
        return speed * math.cos(phi)
    return speed


@kernel
def front_speed_rate(model: float, speed: float, phi: float, omega: float) -> float:
    """d/dt of the front-point speed at held drive: 0 (FWDS), ``V tan(phi) omega`` (eq. 2)."""
    if model == CONVENTIONAL:
        return speed * math.tan(phi) * omega
    return 0.0


@kernel
def yaw_rate_slope(car: FloatArray, nu: float, phi: float, two: float, scalar: bool
                   ) -> float:
    """d(theta')/d(phi) at held drive: ``nu cos(phi) / d`` (FWDS), ``nu / (d cos^2 phi)``."""
    d = float(car[WHEELBASE])
    if car[MODEL] == CONVENTIONAL:
        return float(nu / (d * square(math.cos(phi), two, scalar)))
    return nu * math.cos(phi) / d


# The models' own derivatives, compiled for floats (numpy's functions on numbers, so numba
# takes them as they are): the model's equations are written once.
Derivative = Callable[[float, float, float, float, float], tuple[float, float, float, float]]
_fwds_derivative = cast(Derivative, kernel(fwds_model.derivative))
_conventional_derivative = cast(Derivative, kernel(conventional_model.derivative))


@kernel
def _rates(conventional: bool, theta: float, phi: float, nu: float, omega: float, d: float,
           moving: float) -> tuple[float, float, float, float]:
    """The model's own eq. (4) or eq. (2) at the front point (its module's ``derivative``,
    compiled), the body's rates scaled by ``moving``."""
    if conventional:
        dx, dy, dth, dph = _conventional_derivative(theta, phi, nu, omega, d)
    else:
        dx, dy, dth, dph = _fwds_derivative(theta, phi, nu, omega, d)
    return dx * moving, dy * moving, dth * moving, dph


@kernel
def advance(car: FloatArray, x: float, y: float, theta: float, phi: float, nu: float,
            omega: float, dt: float
            ) -> tuple[float, float, float, float, float, float, bool, bool]:
    """:func:`fwds_kinematics.integrate.advance`: limits, jam, one RK4 step.

    Returns ``(x, y, theta, phi, nu_applied, omega_applied, saturated, jammed)``.
    """
    nu, omega, cut = saturate(nu, omega, phi, car, dt)
    jam = jammed(car, phi, nu)
    x, y, theta, phi = rk4(car[MODEL] == CONVENTIONAL, x, y, theta, phi, nu, omega,
                           car[WHEELBASE], dt, 0.0 if jam else 1.0)
    return x, y, theta, phi, nu, omega, cut, jam


@kernel
def rk4(conventional: bool, x: float, y: float, theta: float, phi: float, nu: float,
        omega: float, d: float, dt: float, moving: float) -> tuple[float, float, float, float]:
    """:func:`fwds_kinematics.integrate.rk4_step`: one RK4 step, the inputs held."""
    h = 0.5 * dt
    a1, a2, a3, a4 = _rates(conventional, theta, phi, nu, omega, d, moving)
    b1, b2, b3, b4 = _rates(conventional, theta + h * a3, phi + h * a4, nu, omega, d, moving)
    c1, c2, c3, c4 = _rates(conventional, theta + h * b3, phi + h * b4, nu, omega, d, moving)
    e1, e2, e3, e4 = _rates(conventional, theta + dt * c3, phi + dt * c4, nu, omega, d, moving)
    s = dt / 6.0
    return (x + s * (a1 + 2.0 * b1 + 2.0 * c1 + e1), y + s * (a2 + 2.0 * b2 + 2.0 * c2 + e2),
            theta + s * (a3 + 2.0 * b3 + 2.0 * c3 + e3),
            phi + s * (a4 + 2.0 * b4 + 2.0 * c4 + e4))


@kernel
def predict(car: FloatArray, x: float, y: float, theta: float, phi: float, speed: float,
            omega: float, age: float, steps: int) -> tuple[float, float, float, float, float]:
    """:func:`fwds_kinematics.prediction.predict` of a leader (``car``, its limits unused)
    ``age`` (s) ahead in ``steps`` RK4 steps, its drive and ``omega`` held:
    ``(x, y, theta, phi, front-point speed)``."""
    nu = drive_speed(car, speed, phi)
    conventional = car[MODEL] == CONVENTIONAL
    for _ in range(steps):
        x, y, theta, phi = rk4(conventional, x, y, theta, phi, nu, omega, car[WHEELBASE],
                               age / steps, 1.0)
    return x, y, theta, phi, front_speed(car, nu, phi)
