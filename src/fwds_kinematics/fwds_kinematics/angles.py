"""Angle helpers shared by every module (radians throughout)."""

from __future__ import annotations

import numpy as np

from fwds_kinematics.arrays import FloatArray


def wrap(angle: FloatArray) -> FloatArray:
    """Wrap an angle (rad) to [-pi, pi)."""
    return np.asarray((np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi, dtype=np.float64)


def circular_mean(a: FloatArray, b: FloatArray) -> FloatArray:
    """The mean direction of two angles (rad): the bisector of the shorter arc."""
    return wrap(np.asarray(a) + 0.5 * wrap(np.asarray(b) - np.asarray(a)))
