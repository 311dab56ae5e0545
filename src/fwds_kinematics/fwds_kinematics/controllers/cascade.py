"""The speed-scaled law on the corrected chain (docs/math.md), in the xi coordinates of eq. (16):

    u1 = u1d - k0 xi4,
    u2 = u2d - 3 lam |u1d| xi3 - 3 lam^2 u1d xi2 - lam^3 |u1d| xi1.

Linearised, the loop is ``(s + k0)(s + lam |u1d|)^3``: its poles sit at ``lam`` per metre
travelled, whatever the speed, and there is no denominator to guard.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.both_engines import Real
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.controllers.chain_law import ChainTerms, apply_chain_law
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture


@dataclass(frozen=True)
class CascadeGains:
    """``k0`` (1/s) on the along-track error and ``lam`` (1/m) for the lateral chain."""

    k0: float = 1.0
    lam: float = 2.0


def law(xi1: Real, xi2: Real, xi3: Real, xi4: Real, u1d: Real, u2d: Real, k0: float,
        lam: float, lam2: float, lam3: float) -> tuple[Real, Real]:
    """``(u1, u2)`` on numbers, ``lam2`` and ``lam3`` the powers of ``lam`` (numpy's arrays,
    or floats under numba: :mod:`fwds_kinematics.compiled.laws` compiles this same function)."""
    speed = np.abs(u1d)
    u1 = u1d - k0 * xi4
    u2 = u2d - 3.0 * lam * speed * xi3 - 3.0 * lam2 * u1d * xi2 - (lam3 * speed * xi1)
    return u1, u2


def chain_inputs(
    gains: CascadeGains, terms: ChainTerms
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """``(u1, u2, guarded)`` (:func:`law`); nothing is ever guarded."""
    xi, lam = terms.xi, gains.lam
    u1, u2 = law(xi.xi1, xi.xi2, xi.xi3, xi.xi4, terms.u1d, terms.u2d, gains.k0, lam, lam**2,
                 lam**3)
    return u1, u2, np.zeros(np.shape(u1), dtype=np.bool_)


def control(gains: CascadeGains, follower: Posture, reference: Reference, wheelbase: float
            ) -> LawOutput:
    """The speed-scaled law in the caller's (rotated) frame."""
    return apply_chain_law(lambda terms: chain_inputs(gains, terms), follower, reference,
                           wheelbase)
