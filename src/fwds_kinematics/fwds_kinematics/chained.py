"""The corrected chained form on the rear-axle point (docs/math.md; replaces the paper's eqs. 7-8).

State map, valid for ``|theta| < 90 deg`` and ``|phi| < 90 deg`` (d the wheelbase, m):

    z1 = x_r,  z2 = tan(phi) / (d cos^3 theta),  z3 = tan(theta),  z4 = y_r,

with ``(x_r, y_r)`` the rear axle. Input map, with ``v_r`` the rear axle's speed (m/s; for the
FWDS car ``v_r = nu cos phi``, for the conventional car ``v_r = nu``):

    u1 = v_r cos(theta),
    u2 = omega / (d cos^2 phi cos^3 theta) + 3 v_r tan^2(phi) sin(theta) / (d^2 cos^4 theta),

so that ``z1' = u1, z2' = u2, z3' = z2 u1, z4' = z3 u1`` (eq. 10). Its inverse is
:func:`from_chain_inputs`; :func:`regularity` stands in for condition (6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.state import Posture


@dataclass(frozen=True)
class Chain:
    """Chained-form coordinates ``(z1, z2, z3, z4)`` (m, 1/m, -, m)."""

    z1: FloatArray
    z2: FloatArray
    z3: FloatArray
    z4: FloatArray


def to_chain(posture: Posture, wheelbase: float) -> Chain:
    """The chained-form state of a front-point posture (rear-axle map above)."""
    x_r, y_r = posture.rear_axle(wheelbase)
    cos_t = np.cos(posture.theta)
    z2 = np.tan(posture.phi) / (wheelbase * cos_t**3)
    return Chain(x_r, z2, np.tan(posture.theta), y_r)


def from_chain(chain: Chain, wheelbase: float) -> Posture:
    """Inverse of :func:`to_chain` on its domain ``|theta|, |phi| < 90 deg``."""
    theta = np.arctan(chain.z3)
    cos_t = np.cos(theta)
    phi = np.arctan(chain.z2 * wheelbase * cos_t**3)
    return Posture(chain.z1 + wheelbase * cos_t, chain.z4 + wheelbase * np.sin(theta), theta, phi)


def to_chain_inputs(
    rear_speed: FloatArray, omega: FloatArray, theta: FloatArray, phi: FloatArray,
    wheelbase: float,
) -> tuple[FloatArray, FloatArray]:
    """``(u1, u2)`` from the rear-axle speed ``v_r`` (m/s) and steering rate ``omega`` (rad/s)."""
    cos_t, cos_p = np.cos(theta), np.cos(phi)
    u1 = rear_speed * cos_t
    u2 = omega / (wheelbase * cos_p**2 * cos_t**3) + 3.0 * rear_speed * np.tan(phi) ** 2 * np.sin(
        theta
    ) / (wheelbase**2 * cos_t**4)
    return u1, u2


def from_chain_inputs(
    u1: FloatArray, u2: FloatArray, theta: FloatArray, phi: FloatArray, wheelbase: float
) -> tuple[FloatArray, FloatArray]:
    """Inverse input map: ``(v_r, omega)`` from ``(u1, u2)`` (docs/math.md's inverse, with
    ``nu = v_r / cos phi`` for the FWDS car)."""
    cos_t, cos_p = np.cos(theta), np.cos(phi)
    rear_speed = u1 / cos_t
    omega = wheelbase * cos_p**2 * cos_t**3 * u2 - 3.0 * u1 * np.sin(phi) ** 2 * np.sin(theta) / (
        wheelbase * cos_t**2
    )
    return rear_speed, omega


def regularity(theta: FloatArray, phi: FloatArray) -> FloatArray:
    """How far the map is from singular: ``min(|cos theta|, |cos phi|)``, in (0, 1].

    Condition (6) of the paper (``df_i/dq_{i-1} != 0``) holds exactly where this is positive;
    the map's conditioning degrades as it nears 0.
    """
    return np.minimum(np.abs(np.cos(theta)), np.abs(np.cos(phi)))
