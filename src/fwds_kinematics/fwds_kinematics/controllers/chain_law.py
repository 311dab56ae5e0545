"""The pipeline shared by the laws designed on the corrected chain (backstepping, cascade).

Map follower and reference to chained form (:mod:`fwds_kinematics.chained`), form ``xi``
(eq. 16), let the law choose ``(u1, u2)``, and map back to the front point's speed and the
steering rate. The rear-axle speed is ``v_r = V cos phi`` for both car models, ``V`` being the
front point's speed. The inverse divides by ``cos theta`` and ``cos phi``: both are floored at
``MIN_COS`` (the angle clipped for the inverse only) and the floor is reported as a guard.

Written once, on numbers (:func:`chain_numbers`, :func:`from_chain_numbers`): the numpy engine
calls them on arrays and the compiled engine compiles these same functions for floats
(:mod:`fwds_kinematics.compiled.laws`). A square is taken as numpy takes it
(:func:`fwds_kinematics.both_engines.square`), so the two agree to the bit where the CPU's
functions do.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.both_engines import Real, square
from fwds_kinematics.chain_error import Xi
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture

MIN_COS = 0.05
"""Floor on |cos phi| and |cos theta| where the inverse maps divide by them."""
MAX_FLOORED = float(np.arccos(MIN_COS))
"""The angle past which the inverse clips: ``|cos| = MIN_COS``."""

def chain_numbers(x: Real, y: Real, theta: Real, phi: Real, ref_x: Real, ref_y: Real,
                  ref_theta: Real, ref_phi: Real, nu_d: Real, omega_d: Real, wheelbase: float,
                  two: float, scalar: bool
                  ) -> tuple[Real, Real, Real, Real, Real, Real, Real]:
    """``(xi1, xi2, xi3, xi4, z2, u1d, u2d)``: eq. (16) between the follower's and the
    reference's chain state (eq. 10's map at the rear axle), the follower's ``z2`` and the
    reference's chain inputs."""
    d = wheelbase
    cos_t, cos_rt = np.cos(theta), np.cos(ref_theta)
    z1, z3, z4 = x - d * np.cos(theta), np.tan(theta), y - d * np.sin(theta)
    z2 = np.tan(phi) / (d * cos_t**3.0)
    w1, w3, w4 = ref_x - d * np.cos(ref_theta), np.tan(ref_theta), ref_y - d * np.sin(ref_theta)
    w2 = np.tan(ref_phi) / (d * cos_rt**3.0)
    rear_speed = nu_d * np.cos(ref_phi)
    u1d = rear_speed * cos_rt
    u2d = omega_d / (d * square(np.cos(ref_phi), two, scalar) * cos_rt**3.0) + (
        3.0 * rear_speed * square(np.tan(ref_phi), two, scalar) * np.sin(ref_theta)
        / (d**two * cos_rt**4.0))
    z1e, z2e, z3e, z4e = z1 - w1, z2 - w2, z3 - w3, z4 - w4
    return z4e - z3 * z1e, z3e - z2 * z1e, z2e, z1e, z2, u1d, u2d


def from_chain_numbers(u1: Real, u2: Real, theta: Real, phi: Real, wheelbase: float,
                       guarded: Any, two: float, scalar: bool) -> tuple[Real, Real, Any]:
    """The inverse input map with ``|cos|`` floored at :data:`MIN_COS`: ``(V, omega,
    guarded)``, the floor added to ``guarded``."""
    d = wheelbase
    floored = (np.abs(np.cos(theta)) < MIN_COS) | (np.abs(np.cos(phi)) < MIN_COS)
    theta = np.minimum(np.maximum(theta, -MAX_FLOORED), MAX_FLOORED)
    phi = np.minimum(np.maximum(phi, -MAX_FLOORED), MAX_FLOORED)
    cos_t, cos_p = np.cos(theta), np.cos(phi)
    rear_speed = u1 / cos_t
    omega = d * square(cos_p, two, scalar) * cos_t**3.0 * u2 - 3.0 * u1 * square(
        np.sin(phi), two, scalar) * np.sin(theta) / (d * square(cos_t, two, scalar))
    return rear_speed / np.cos(phi), omega, guarded | floored


@dataclass(frozen=True)
class ChainTerms:
    """What a chain law needs: ``xi``, the follower's ``z2`` and the reference inputs."""

    xi: Xi
    z2: FloatArray
    u1d: FloatArray
    u2d: FloatArray


ChainLaw = Callable[[ChainTerms], tuple[FloatArray, FloatArray, BoolArray]]


def chain_terms(follower: Posture, reference: Reference, wheelbase: float) -> ChainTerms:
    """Chain state, reference inputs and ``xi`` for one step (:func:`chain_numbers`)."""
    ref = reference.posture
    xi1, xi2, xi3, xi4, z2, u1d, u2d = chain_numbers(
        follower.x, follower.y, follower.theta, follower.phi, ref.x, ref.y, ref.theta, ref.phi,
        reference.nu, reference.omega, wheelbase, 2.0, _scalar(follower))
    return ChainTerms(Xi(xi1, xi2, xi3, xi4), z2, u1d, u2d)


def apply_chain_law(
    law: ChainLaw, follower: Posture, reference: Reference, wheelbase: float
) -> LawOutput:
    """Run ``law`` and map its ``(u1, u2)`` back to ``(V, omega)``
    (:func:`from_chain_numbers`)."""
    u1, u2, guarded = law(chain_terms(follower, reference, wheelbase))
    speed, omega, any_guard = from_chain_numbers(u1, u2, follower.theta, follower.phi,
                                                 wheelbase, guarded, 2.0, _scalar(follower))
    return LawOutput(speed, omega, np.asarray(any_guard))


def _scalar(posture: Posture) -> bool:
    """Whether the numbers are one scenario's (numpy then squares by ``pow``)."""
    return bool(np.ndim(posture.x) == 0)
