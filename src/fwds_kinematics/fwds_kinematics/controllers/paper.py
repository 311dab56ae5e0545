"""The paper's controller exactly as printed, for reproducing its failures (docs/math.md).

Built on the invalid chain of eqs. (7)-(8) (:mod:`fwds_kinematics.paper_chained`), with the
xi list printed after eq. (23) (signs of xi2 and xi3 flipped against eq. 16, and
``z2 = sin(phi) sec^3(theta + phi_d) / d``), the law of eq. (23) and the inversion of eq. (24),
which divides by ``d^2 [...]`` instead of ``d [...]``. Nothing is guarded: a zero denominator
gives an infinite or undefined command, which the car refuses (it stops) and the run reports.

Written once (:func:`law`, on numbers): the numpy engine calls it on arrays and the compiled
engine compiles this same function for floats (:mod:`fwds_kinematics.compiled.laws`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.both_engines import Real, square
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture


@dataclass(frozen=True)
class PaperGains:
    """``k1``, ``k2`` of eq. (23)."""

    k1: float = 2.3
    k2: float = 1.3


def law(x: Real, y: Real, th: Real, ph: Real, rx: Real, ry: Real, rth: Real, rph: Real,
        nu_d: Real, omega_d: Real, d: float, k1: float, k2: float, two: float, scalar: bool
        ) -> tuple[Real, Real]:
    """``(nu, omega)``: eq. (8)'s reference inputs (:func:`fwds_kinematics.paper_chained.
    steer_gain`, :func:`~fwds_kinematics.paper_chained.drift_term`), the printed xi list, eq.
    (23) and the inversion of eq. (24), on numbers (squares as :func:`~fwds_kinematics.
    both_engines.square` takes them)."""
    psi, psi_d = th + ph, rth + rph
    sec_r = 1.0 / np.cos(psi_d)
    steer_gain = (3.0 * np.sin(rph) * np.sin(psi_d) * sec_r**4.0 + np.cos(rph) * sec_r**3.0) / d
    d2 = d**two
    drift = 3.0 * np.sin(psi_d) * square(np.sin(rph), two, scalar) * nu_d / (
        np.cos(psi_d) ** 4.0 * d2)
    u1d = nu_d * np.cos(psi_d)
    u2d = steer_gain * omega_d + drift
    sec3 = 1.0 / np.cos(psi) ** 3.0
    xi1 = y - ry - np.tan(psi) * (x - rx)
    xi2 = np.tan(psi_d) - np.tan(psi) - np.sin(ph) * sec3 * (x - rx) / d
    xi3 = (np.sin(rph) / np.cos(psi_d) ** 3.0 - np.sin(ph) * sec3) / d
    xi4 = x - rx
    z2 = np.sin(ph) / np.cos(th + rph) ** 3.0 / d
    u2 = u2d - 2.0 * u1d * xi2 - k1 * (xi1 + xi3)
    u1 = u1d + (u2 * xi2 - k2 * xi4) / (1.0 - 2.0 * xi1 * z2 - z2 * xi3)
    nu = u1 / np.cos(psi)
    sec4 = 1.0 / np.cos(psi) ** 4.0
    omega = (u2 * d2 - 3.0 * np.sin(psi) * square(np.sin(ph), two, scalar) * sec4 * nu) / (
        d2 * (3.0 * np.sin(ph) * np.sin(psi) * sec4 + np.cos(ph) * sec3))
    return nu, omega


def control(gains: PaperGains, follower: Posture, reference: Reference, wheelbase: float
            ) -> LawOutput:
    """Eqs. (23)-(24) as printed, in world coordinates (the paper rotates nothing)."""
    ref = reference.posture
    with np.errstate(all="ignore"):
        nu, omega = law(follower.x, follower.y, follower.theta, follower.phi, ref.x, ref.y,
                        ref.theta, ref.phi, reference.nu, reference.omega, wheelbase,
                        gains.k1, gains.k2, 2.0, bool(np.ndim(follower.x) == 0))
    return LawOutput(nu, omega, np.zeros(np.shape(nu), dtype=np.bool_))
