"""Compiled tracking laws: the paper's eqs. (23)-(24) as printed, backstepping (eqs. 20/22)
and the speed-scaled cascade on the corrected chain (eqs. 10, 14-16 with its inverse input
map), and the front-point law (docs/math.md).

Operation for operation like :mod:`fwds_kinematics.controllers` and
:mod:`fwds_kinematics.chained`; the front-point law is not written here but compiled from the
numpy engine's own (:func:`fwds_kinematics.controllers.front_point.law`). Every law takes the
follower's posture ``(x, y, theta, phi)`` and its reference posture (m, rad) in the caller's
frame, the reference speed ``nu_d`` (m/s), steering rate ``omega_d`` (rad/s) and
path-direction rate ``psi_rate`` (rad/s), the wheelbase ``d`` (m) and a gains array, and
returns ``(V, omega, guarded)``: the front point's speed (m/s), the steering rate (rad/s) and
whether a guard changed the output.

Gains arrays: paper ``(k1, k2)``; backstepping ``(k1, k2, min_denominator)``; cascade
``(k0, lam, lam**2, lam**3)`` (the powers computed by Python, as the numpy path does);
front point ``(k_x, k_y, k_psi)``.
"""

from __future__ import annotations

import math

import numpy as np

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.compiled.jit import kernel
from fwds_kinematics.compiled.kinematics import clip, square
from fwds_kinematics.controllers.chain_law import MIN_COS
from fwds_kinematics.controllers.front_point import law as front_point_law

PAPER, BACKSTEPPING, CASCADE, FRONT_POINT = range(4)
MAX_FLOORED = float(np.arccos(MIN_COS))
"""The angle limit of :func:`fwds_kinematics.controllers.chain_law._floored`."""


@kernel
def paper(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
          rph: float, nu_d: float, omega_d: float, d: float, gains: FloatArray, two: float,
          scalar: bool) -> tuple[float, float, bool]:
    """Eqs. (23)-(24) as printed (eq. 8's u2d, the printed xi list and inversion)."""
    psi, psi_d = th + ph, rth + rph
    sec_r = 1.0 / math.cos(psi_d)
    steer_gain = (3.0 * math.sin(rph) * math.sin(psi_d) * sec_r ** 4.0
                  + math.cos(rph) * sec_r ** 3.0) / d
    d2 = d**two
    drift = 3.0 * math.sin(psi_d) * square(math.sin(rph), two, scalar) * nu_d / (
        math.cos(psi_d) ** 4.0 * d2)
    u1d = nu_d * math.cos(psi_d)
    u2d = steer_gain * omega_d + drift
    sec3 = 1.0 / math.cos(psi) ** 3.0
    xi1 = y - ry - math.tan(psi) * (x - rx)
    xi2 = math.tan(psi_d) - math.tan(psi) - math.sin(ph) * sec3 * (x - rx) / d
    xi3 = (math.sin(rph) / math.cos(psi_d) ** 3.0 - math.sin(ph) * sec3) / d
    xi4 = x - rx
    z2 = math.sin(ph) / math.cos(th + rph) ** 3.0 / d
    u2 = u2d - 2.0 * u1d * xi2 - gains[0] * (xi1 + xi3)
    u1 = u1d + (u2 * xi2 - gains[1] * xi4) / (1.0 - 2.0 * xi1 * z2 - z2 * xi3)
    nu = u1 / math.cos(psi)
    sec4 = 1.0 / math.cos(psi) ** 4.0
    omega = (u2 * d2 - 3.0 * math.sin(psi) * square(math.sin(ph), two, scalar) * sec4 * nu) / (
        d2 * (3.0 * math.sin(ph) * math.sin(psi) * sec4 + math.cos(ph) * sec3))
    return nu, omega, False


@kernel
def _to_chain(x: float, y: float, theta: float, phi: float, d: float
              ) -> tuple[float, float, float, float]:
    """The corrected chained state ``(z1, z2, z3, z4)`` at the rear axle (eq. 10's map)."""
    cos_t = math.cos(theta)
    return (x - d * math.cos(theta), math.tan(phi) / (d * cos_t ** 3.0), math.tan(theta),
            y - d * math.sin(theta))


@kernel
def _chain_terms(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
                 rph: float, nu_d: float, omega_d: float, d: float, two: float, scalar: bool
                 ) -> tuple[float, float, float, float, float, float, float]:
    """``(xi1, xi2, xi3, xi4, z2, u1d, u2d)``: eq. (16) and the reference's chain inputs."""
    z1, z2, z3, z4 = _to_chain(x, y, th, ph, d)
    w1, w2, w3, w4 = _to_chain(rx, ry, rth, rph, d)
    rear_speed = nu_d * math.cos(rph)
    cos_t, cos_p = math.cos(rth), math.cos(rph)
    u1d = rear_speed * cos_t
    u2d = omega_d / (d * square(cos_p, two, scalar) * cos_t ** 3.0) + 3.0 * rear_speed * square(
        math.tan(rph), two, scalar) * math.sin(rth) / (d**two * cos_t ** 4.0)
    z1e, z2e, z3e, z4e = z1 - w1, z2 - w2, z3 - w3, z4 - w4
    return z4e - z3 * z1e, z3e - z2 * z1e, z2e, z1e, z2, u1d, u2d


@kernel
def _from_chain(u1: float, u2: float, th: float, ph: float, d: float, guarded: bool,
                two: float, scalar: bool) -> tuple[float, float, bool]:
    """The inverse input map with ``|cos|`` floored at MIN_COS: ``(V, omega, guarded)``."""
    theta = clip(th, -MAX_FLOORED, MAX_FLOORED)
    phi = clip(ph, -MAX_FLOORED, MAX_FLOORED)
    floored = abs(math.cos(th)) < MIN_COS or abs(math.cos(ph)) < MIN_COS
    cos_t, cos_p = math.cos(theta), math.cos(phi)
    rear_speed = u1 / cos_t
    omega = d * square(cos_p, two, scalar) * cos_t ** 3.0 * u2 - 3.0 * u1 * square(
        math.sin(phi), two, scalar) * math.sin(theta) / (d * square(cos_t, two, scalar))
    return rear_speed / math.cos(phi), omega, guarded or floored


@kernel
def backstepping(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
                 rph: float, nu_d: float, omega_d: float, d: float, gains: FloatArray,
                 two: float, scalar: bool) -> tuple[float, float, bool]:
    """Eqs. (20) and (22) with the denominator floored at ``min_denominator``."""
    xi1, xi2, xi3, xi4, z2, u1d, u2d = _chain_terms(x, y, th, ph, rx, ry, rth, rph, nu_d,
                                                    omega_d, d, two, scalar)
    k1, k2, floor = gains[0], gains[1], gains[2]
    u2 = u2d - 2.0 * u1d * xi2 - k1 * (xi1 + xi3)
    denominator = 1.0 - 2.0 * xi1 * z2 - z2 * xi3
    guarded = denominator < floor
    held = denominator if (denominator >= floor or math.isnan(denominator)) else floor
    u1 = u1d + (u2 * xi2 - k2 * xi4) / held
    return _from_chain(u1, u2, th, ph, d, guarded, two, scalar)


@kernel
def cascade(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
            rph: float, nu_d: float, omega_d: float, d: float, gains: FloatArray, two: float,
            scalar: bool) -> tuple[float, float, bool]:
    """``u1 = u1d - k0 xi4``, ``u2 = u2d - 3 lam |u1d| xi3 - 3 lam^2 u1d xi2 - lam^3 |u1d| xi1``."""
    xi1, xi2, xi3, xi4, _, u1d, u2d = _chain_terms(x, y, th, ph, rx, ry, rth, rph, nu_d,
                                                   omega_d, d, two, scalar)
    k0, lam, lam2, lam3 = gains[0], gains[1], gains[2], gains[3]
    speed = abs(u1d)
    u1 = u1d - k0 * xi4
    u2 = u2d - 3.0 * lam * speed * xi3 - 3.0 * lam2 * u1d * xi2 - (lam3 * speed * xi1)
    return _from_chain(u1, u2, th, ph, d, False, two, scalar)


_front_point = kernel(front_point_law)
"""The numpy engine's own front-point law, compiled for floats."""


@kernel
def front_point(x: float, y: float, th: float, ph: float, rx: float, ry: float, rth: float,
                rph: float, nu_d: float, psi_rate_d: float, d: float, gains: FloatArray
                ) -> tuple[float, float, bool]:
    """:func:`fwds_kinematics.controllers.front_point.law` (takes the path-direction rate, not
    ``omega_d``); never guarded."""
    speed, omega = _front_point(x, y, th, ph, rx, ry, rth, rph, nu_d, psi_rate_d, d, gains[0],
                                gains[1], gains[2])
    return speed, omega, False


@kernel
def run_law(law: int, x: float, y: float, th: float, ph: float, rx: float, ry: float,
            rth: float, rph: float, nu_d: float, omega_d: float, psi_rate_d: float, d: float,
            gains: FloatArray, two: float, scalar: bool) -> tuple[float, float, bool]:
    """Dispatch on the law code (PAPER, BACKSTEPPING, CASCADE, FRONT_POINT)."""
    if law == PAPER:
        return paper(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d, gains, two, scalar)
    if law == BACKSTEPPING:
        return backstepping(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d, gains, two, scalar)
    if law == CASCADE:
        return cascade(x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d, d, gains, two, scalar)
    return front_point(x, y, th, ph, rx, ry, rth, rph, nu_d, psi_rate_d, d, gains)
