"""The front-point law (docs/math.md): no chained form, no singularity at phi = ±90 deg.

The front point moves like a unicycle with heading ``psi = theta + phi``. With the errors in
its frame, ``(e_x, e_y) = R(-psi)(p_d - p)`` and ``e_psi = psi_d - psi``:

    V = nu_d cos(e_psi) + k_x e_x,
    psi' = psi_d' + nu_d (k_y e_y + k_psi sin(e_psi)),
    omega = psi' - V sin(phi) / d,

since ``psi' = theta' + phi'`` and ``theta' = V sin(phi) / d`` for both car models. The body
heading follows as a stable trailer while ``V > 0``.

Written once (:func:`law`): the numpy engine calls it on arrays, and the compiled engine
compiles this same function for floats (:mod:`fwds_kinematics.compiled.laws`); the two give
the same bits where the CPU's functions do (docs/architecture.md, "What the two engines
promise").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.both_engines import Real
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture


@dataclass(frozen=True)
class FrontPointGains:
    """``k_x`` (1/s) along track, ``k_y`` (1/m^2) across, ``k_psi`` (1/m) on the heading."""

    k_x: float = 1.0
    k_y: float = 4.0
    k_psi: float = 4.0


TWO_PI = 2.0 * np.pi


def law(x: Real, y: Real, theta: Real, phi: Real, ref_x: Real, ref_y: Real, ref_theta: Real,
        ref_phi: Real, nu_d: Real, psi_rate_d: Real, wheelbase: float, k_x: float, k_y: float,
        k_psi: float) -> tuple[Real, Real]:
    """``(V, omega)`` (m/s, rad/s) of the follower at ``(x, y, theta, phi)`` tracking the
    reference posture with front-point speed ``nu_d`` and path-direction rate ``psi_rate_d``.
    Only numpy's functions and arithmetic, so numba compiles it as it stands."""
    psi = theta + phi
    dx, dy = ref_x - x, ref_y - y
    c, s = np.cos(psi), np.sin(psi)
    e_x, e_y = c * dx + s * dy, -s * dx + c * dy
    e_psi = (ref_theta + ref_phi - psi + np.pi) % TWO_PI - np.pi  # wrapped to [-pi, pi)
    speed = nu_d * np.cos(e_psi) + k_x * e_x
    psi_rate = psi_rate_d + nu_d * (k_y * e_y + k_psi * np.sin(e_psi))
    return speed, psi_rate - speed * np.sin(phi) / wheelbase


def control(
    gains: FrontPointGains, follower: Posture, reference: Reference, wheelbase: float
) -> LawOutput:
    """The front-point law (frame-independent)."""
    ref = reference.posture
    speed, omega = law(follower.x, follower.y, follower.theta, follower.phi, ref.x, ref.y,
                       ref.theta, ref.phi, reference.nu, reference.psi_rate, wheelbase,
                       gains.k_x, gains.k_y, gains.k_psi)
    return LawOutput(np.asarray(speed, dtype=np.float64), np.asarray(omega, dtype=np.float64),
                     np.zeros(np.shape(speed), dtype=np.bool_))
