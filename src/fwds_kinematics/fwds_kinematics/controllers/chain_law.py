"""The pipeline shared by the laws designed on the corrected chain (backstepping, cascade).

Map follower and reference to chained form (:mod:`fwds_kinematics.chained`), form ``xi``
(eq. 16), let the law choose ``(u1, u2)``, and map back to the front point's speed and the
steering rate. The rear-axle speed is ``v_r = V cos phi`` for both car models, ``V`` being the
front point's speed. The inverse divides by ``cos theta`` and ``cos phi``: both are floored at
``MIN_COS`` (the angle clipped for the inverse only) and the floor is reported as a guard.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.chain_error import Xi, xi_coordinates
from fwds_kinematics.chained import from_chain_inputs, to_chain, to_chain_inputs
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture

MIN_COS = 0.05
"""Floor on |cos phi| and |cos theta| where the inverse maps divide by them."""


@dataclass(frozen=True)
class ChainTerms:
    """What a chain law needs: ``xi``, the follower's ``z2`` and the reference inputs."""

    xi: Xi
    z2: FloatArray
    u1d: FloatArray
    u2d: FloatArray


ChainLaw = Callable[[ChainTerms], tuple[FloatArray, FloatArray, BoolArray]]


def chain_terms(follower: Posture, reference: Reference, wheelbase: float) -> ChainTerms:
    """Chain state, reference inputs and ``xi`` for one step."""
    ref = reference.posture
    z = to_chain(follower, wheelbase)
    z_d = to_chain(ref, wheelbase)
    u1d, u2d = to_chain_inputs(reference.nu * np.cos(ref.phi), reference.omega, ref.theta,
                               ref.phi, wheelbase)
    return ChainTerms(xi_coordinates(z, z_d), z.z2, u1d, u2d)


def apply_chain_law(
    law: ChainLaw, follower: Posture, reference: Reference, wheelbase: float
) -> LawOutput:
    """Run ``law`` and map its ``(u1, u2)`` back to ``(V, omega)``."""
    u1, u2, guarded = law(chain_terms(follower, reference, wheelbase))
    theta, theta_floored = _floored(follower.theta)
    phi, phi_floored = _floored(follower.phi)
    rear_speed, omega = from_chain_inputs(u1, u2, theta, phi, wheelbase)
    return LawOutput(rear_speed / np.cos(phi), omega,
                     np.asarray(guarded | theta_floored | phi_floored))


def _floored(angle: FloatArray) -> tuple[FloatArray, BoolArray]:
    """``angle`` moved, where needed, so that ``|cos angle| >= MIN_COS`` (and where it was)."""
    limit = float(np.arccos(MIN_COS))
    return np.clip(angle, -limit, limit), np.asarray(np.abs(np.cos(angle)) < MIN_COS)
