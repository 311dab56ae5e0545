"""The paper's chained form, eqs. (7)-(8), kept only to show that it is not one (docs/math.md).

With ``psi = theta + phi`` on the front point:

    z1 = x,  z2 = sin(phi) sec^3(psi) / d,  z3 = tan(psi),  z4 = y,  u1 = nu cos(psi),
    u2 = [3 sin(phi) sin(psi) sec^4(psi) + cos(phi) sec^3(psi)] omega / d
         + 3 sin(psi) sin^2(phi) sec^4(psi) nu / d^2                      (eq. 8, as printed)

Along eq. (4), ``z3' = z2 u1 + omega sec^2(psi)``: ``z3`` depends on ``phi`` directly, so the
system is not chained and nothing built on it (eqs. 13-24 as printed) is valid. Do not use for
control; the ``paper`` controller reproduces it on purpose.
"""

from __future__ import annotations

import numpy as np

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.chained import Chain
from fwds_kinematics.state import Posture


def to_paper_chain(posture: Posture, wheelbase: float) -> Chain:
    """Eq. (7) as printed."""
    psi = posture.theta + posture.phi
    sec = 1.0 / np.cos(psi)
    return Chain(posture.x, np.sin(posture.phi) * sec**3 / wheelbase, np.tan(psi), posture.y)


def steer_gain(theta: FloatArray, phi: FloatArray, wheelbase: float) -> FloatArray:
    """The factor of ``omega`` in eq. (8).

    ``[3 sin(phi) sin(psi) sec^4(psi) + cos(phi) sec^3(psi)] / d``
    """
    psi = theta + phi
    sec = 1.0 / np.cos(psi)
    return (3.0 * np.sin(phi) * np.sin(psi) * sec**4 + np.cos(phi) * sec**3) / wheelbase


def drift_term(theta: FloatArray, phi: FloatArray, nu: FloatArray, wheelbase: float) -> FloatArray:
    """The ``nu`` term of eq. (8): ``3 sin psi sin^2 phi sec^4 psi nu / d^2``."""
    psi = theta + phi
    drift: FloatArray = 3.0 * np.sin(psi) * np.sin(phi) ** 2 * nu / (
        np.cos(psi) ** 4 * wheelbase**2)
    return drift


def to_paper_chain_inputs(
    nu: FloatArray, omega: FloatArray, theta: FloatArray, phi: FloatArray, wheelbase: float
) -> tuple[FloatArray, FloatArray]:
    """Eq. (8) as printed: ``(u1, u2)`` from ``(nu, omega)``."""
    u1 = nu * np.cos(theta + phi)
    return u1, steer_gain(theta, phi, wheelbase) * omega + drift_term(theta, phi, nu, wheelbase)
