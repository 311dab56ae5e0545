"""The front-point law (docs/math.md): no chained form, no singularity at phi = ±90 deg.

The front point moves like a unicycle with heading ``psi = theta + phi``. With the errors in
its frame, ``(e_x, e_y) = R(-psi)(p_d - p)`` and ``e_psi = psi_d - psi``:

    V = nu_d cos(e_psi) + k_x e_x,
    psi' = psi_d' + nu_d (k_y e_y + k_psi sin(e_psi)),
    omega = psi' - V sin(phi) / d,

since ``psi' = theta' + phi'`` and ``theta' = V sin(phi) / d`` for both car models. The body
heading follows as a stable trailer while ``V > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.angles import wrap
from fwds_kinematics.controllers.base import LawOutput
from fwds_kinematics.reference import Reference
from fwds_kinematics.state import Posture


@dataclass(frozen=True)
class FrontPointGains:
    """``k_x`` (1/s) along track, ``k_y`` (1/m^2) across, ``k_psi`` (1/m) on the heading."""

    k_x: float = 1.0
    k_y: float = 4.0
    k_psi: float = 4.0


def control(
    gains: FrontPointGains, follower: Posture, reference: Reference, wheelbase: float
) -> LawOutput:
    """The front-point law (frame-independent)."""
    ref = reference.posture
    psi = follower.theta + follower.phi
    dx, dy = ref.x - follower.x, ref.y - follower.y
    c, s = np.cos(psi), np.sin(psi)
    e_x, e_y = c * dx + s * dy, -s * dx + c * dy
    e_psi = wrap(ref.theta + ref.phi - psi)
    speed = reference.nu * np.cos(e_psi) + gains.k_x * e_x
    psi_rate = reference.psi_rate + reference.nu * (gains.k_y * e_y + gains.k_psi * np.sin(e_psi))
    omega = psi_rate - speed * np.sin(follower.phi) / wheelbase
    return LawOutput(speed, omega, np.zeros(np.shape(speed), dtype=np.bool_))
