"""Backstepping on the corrected chain, eqs. (20) and (22) (docs/math.md, "The controllers"):

    u2 = u2d - 2 u1d xi2 - k1 (xi1 + xi3),
    u1 = u1d + (u2 xi2 - k2 xi4) / (1 - 2 xi1 z2 - z2 xi3),

with ``V = (xi1^2 + xi2^2 + (xi1 + xi3)^2 + xi4^2) / 2`` and ``V' = -k1 (xi1 + xi3)^2 - k2 xi4^2``
(negative semi-definite only). The law is local: the denominator is floored at
``min_denominator`` and the floor is reported as a guard.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.both_engines import Real
from fwds_kinematics.chain_error import Xi
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.controllers.chain_law import ChainTerms, apply_chain_law
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture


@dataclass(frozen=True)
class BacksteppingGains:
    """``k1`` (1/s), ``k2`` (1/s) of eqs. (20)/(22) and the floor of (22)'s denominator."""

    k1: float = 2.3
    k2: float = 1.3
    min_denominator: float = 0.2


def law(xi1: Real, xi2: Real, xi3: Real, xi4: Real, z2: Real, u1d: Real, u2d: Real,
        k1: float, k2: float, min_denominator: float) -> tuple[Real, Real, Any]:
    """Eqs. (20) and (22) on numbers: ``(u1, u2, guarded)`` (numpy's arrays, or floats under
    numba: :mod:`fwds_kinematics.compiled.laws` compiles this same function)."""
    u2 = u2d - 2.0 * u1d * xi2 - k1 * (xi1 + xi3)
    denominator = 1.0 - 2.0 * xi1 * z2 - z2 * xi3
    guarded = denominator < min_denominator
    u1 = u1d + (u2 * xi2 - k2 * xi4) / np.maximum(denominator, min_denominator)
    return u1, u2, guarded


def chain_inputs(
    gains: BacksteppingGains, terms: ChainTerms
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Eqs. (20) and (22): ``(u1, u2, guarded)`` from the chain terms (:func:`law`)."""
    xi: Xi = terms.xi
    u1, u2, guarded = law(xi.xi1, xi.xi2, xi.xi3, xi.xi4, terms.z2, terms.u1d, terms.u2d,
                          gains.k1, gains.k2, gains.min_denominator)
    return u1, u2, np.asarray(guarded)


def control(
    gains: BacksteppingGains, follower: Posture, reference: Reference, wheelbase: float
) -> LawOutput:
    """The backstepping law in the caller's (rotated) frame."""
    return apply_chain_law(lambda terms: chain_inputs(gains, terms), follower, reference,
                           wheelbase)
