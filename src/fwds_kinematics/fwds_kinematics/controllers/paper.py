"""The paper's controller exactly as printed, for reproducing its failures (docs/math.md).

Built on the invalid chain of eqs. (7)-(8) (:mod:`fwds_kinematics.paper_chained`), with the
xi list printed after eq. (23) (signs of xi2 and xi3 flipped against eq. 16, and
``z2 = sin(phi) sec^3(theta + phi_d) / d``), the law of eq. (23) and the inversion of eq. (24),
which divides by ``d^2 [...]`` instead of ``d [...]``. Nothing is guarded: a zero denominator
gives an infinite or undefined command, which the car refuses (it stops) and the run reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.paper_chained import drift_term, steer_gain
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture


@dataclass(frozen=True)
class PaperGains:
    """``k1``, ``k2`` of eq. (23)."""

    k1: float = 2.3
    k2: float = 1.3


def control(gains: PaperGains, follower: Posture, reference: Reference, wheelbase: float
            ) -> LawOutput:
    """Eqs. (23)-(24) as printed, in world coordinates (the paper rotates nothing)."""
    ref = reference.posture
    d = wheelbase
    x, y, th, ph = follower.x, follower.y, follower.theta, follower.phi
    psi, psi_d = th + ph, ref.theta + ref.phi
    with np.errstate(all="ignore"):
        u1d = reference.nu * np.cos(psi_d)
        u2d = steer_gain(ref.theta, ref.phi, d) * reference.omega + drift_term(
            ref.theta, ref.phi, reference.nu, d)
        sec3 = 1.0 / np.cos(psi) ** 3
        xi1 = y - ref.y - np.tan(psi) * (x - ref.x)
        xi2 = np.tan(psi_d) - np.tan(psi) - np.sin(ph) * sec3 * (x - ref.x) / d
        xi3 = (np.sin(ref.phi) / np.cos(psi_d) ** 3 - np.sin(ph) * sec3) / d
        xi4 = x - ref.x
        z2 = np.sin(ph) / np.cos(th + ref.phi) ** 3 / d
        u2 = u2d - 2.0 * u1d * xi2 - gains.k1 * (xi1 + xi3)
        u1 = u1d + (u2 * xi2 - gains.k2 * xi4) / (1.0 - 2.0 * xi1 * z2 - z2 * xi3)
        nu = u1 / np.cos(psi)
        sec4 = 1.0 / np.cos(psi) ** 4
        omega = (u2 * d**2 - 3.0 * np.sin(psi) * np.sin(ph) ** 2 * sec4 * nu) / (
            d**2 * (3.0 * np.sin(ph) * np.sin(psi) * sec4 + np.cos(ph) * sec3)
        )
    return LawOutput(nu, omega, np.zeros(np.shape(nu), dtype=np.bool_))
