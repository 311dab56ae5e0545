"""Chained-form tracking error and the backstepping coordinates, eqs. (14)-(17).

``z_e = z - z_d`` (eq. 14) and the change of coordinates (16):

    xi1 = z4e - z3 z1e,  xi2 = z3e - z2 z1e,  xi3 = z2e,  xi4 = z1e,

with ``z2, z3`` the follower's own chain state. In them the error dynamics are eq. (17) with
docs/math.md's corrected second line:

    xi1' = u1d xi2 - z2 (u1 - u1d) xi4,  xi2' = u1d xi3 - u2 xi4,
    xi3' = u2 - u2d,                     xi4' = u1 - u1d.
"""

from __future__ import annotations

from dataclasses import dataclass

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.chained import Chain


@dataclass(frozen=True)
class Xi:
    """The coordinates of eq. (16)."""

    xi1: FloatArray
    xi2: FloatArray
    xi3: FloatArray
    xi4: FloatArray


def xi_coordinates(z: Chain, z_d: Chain) -> Xi:
    """Eq. (16) from the follower's chain state ``z`` and the reference's ``z_d``."""
    z1e, z2e, z3e, z4e = z.z1 - z_d.z1, z.z2 - z_d.z2, z.z3 - z_d.z3, z.z4 - z_d.z4
    return Xi(z4e - z.z3 * z1e, z3e - z.z2 * z1e, z2e, z1e)


def xi_rates(
    xi: Xi, z2: FloatArray, u1: FloatArray, u2: FloatArray, u1d: FloatArray, u2d: FloatArray
) -> Xi:
    """Eq. (17), corrected: the time derivative of ``xi``."""
    return Xi(
        u1d * xi.xi2 - z2 * (u1 - u1d) * xi.xi4,
        u1d * xi.xi3 - u2 * xi.xi4,
        u2 - u2d,
        u1 - u1d,
    )
