"""Typed robot state, inputs and parameters.

Posture layout (docs/math.md, "Notation"): ``(x, y, theta, phi)`` where ``(x, y)`` is the
front (steered) wheel's contact point in metres, ``theta`` the body heading and ``phi`` the
steering angle relative to the body, both in radians. Both car models use this posture, so the
formation geometry and the topics never depend on the model; eq. (2) is stated at the rear axle
and is converted (``x_r = x - d cos theta``).

Each field may be a float or an array: one robot, or a batch of robots stepped together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.arrays import FloatArray, as_array
from fwds_kinematics.model_kind import ModelKind as ModelKind  # here with the state it types


@dataclass(frozen=True)
class Posture:
    """Front-point posture (m, m, rad, rad); fields are floats or equally shaped arrays."""

    x: FloatArray
    y: FloatArray
    theta: FloatArray
    phi: FloatArray

    @staticmethod
    def of(x: float | FloatArray, y: float | FloatArray, theta: float | FloatArray,
           phi: float | FloatArray) -> Posture:
        """Build a posture, broadcasting the four fields to one shape."""
        if _all_floats(x, y, theta, phi):  # one robot's (a node's): nothing to broadcast
            return Posture(np.array(x), np.array(y), np.array(theta), np.array(phi))
        fields = np.broadcast_arrays(as_array(x), as_array(y), as_array(theta), as_array(phi))
        return Posture(*(np.array(f, dtype=np.float64) for f in fields))

    @staticmethod
    def from_array(values: FloatArray) -> Posture:
        """Inverse of :meth:`as_array`: the first axis holds (x, y, theta, phi)."""
        return Posture(values[0], values[1], values[2], values[3])

    def as_array(self) -> FloatArray:
        """Stack to shape ``(4, ...)``."""
        return np.stack([self.x, self.y, self.theta, self.phi])

    def rear_axle(self, wheelbase: float | FloatArray) -> tuple[FloatArray, FloatArray]:
        """The rear-axle midpoint ``(x_r, y_r)`` (m) for wheelbase ``d`` (m)."""
        return (self.x - wheelbase * np.cos(self.theta), self.y - wheelbase * np.sin(self.theta))


@dataclass(frozen=True)
class DriveInput:
    """A car's inputs: ``nu`` the driven wheel's speed (m/s), ``omega`` the steering rate (rad/s).

    For an FWDS car ``nu`` is the front wheel's speed; for a conventional car the rear wheels'.
    """

    nu: FloatArray
    omega: FloatArray

    @staticmethod
    def of(nu: float | FloatArray, omega: float | FloatArray) -> DriveInput:
        """Build an input pair, broadcasting both fields to one shape."""
        if _all_floats(nu, omega):
            return DriveInput(np.array(nu), np.array(omega))
        a, b = np.broadcast_arrays(as_array(nu), as_array(omega))
        return DriveInput(np.array(a, dtype=np.float64), np.array(b, dtype=np.float64))


def _all_floats(*values: object) -> bool:
    """Whether every value is a Python or numpy float: a 0-d float64 array each, as
    broadcasting them would give, built without it (most of a node's decoding time)."""
    return all(isinstance(v, float) for v in values)


@dataclass(frozen=True)
class Limits:
    """Actuator limits of one car.

    ``max_speed`` (m/s) bounds ``|nu|``, ``max_steer_rate`` (rad/s) bounds ``|omega|``,
    ``max_steer`` (rad) bounds ``|phi|``. ``jam_angle`` (rad) is where a conventional car's
    passive front wheel jams under drive (ignored by the FWDS model, which cannot jam).
    """

    max_speed: float = 10.0
    max_steer_rate: float = 10.0
    max_steer: float = float(np.deg2rad(89.0))
    jam_angle: float = float(np.deg2rad(85.0))


@dataclass(frozen=True)
class RobotParams:
    """One car: its model, wheelbase ``d`` (m, rear axle to front point), wheel radius (m)."""

    model: ModelKind
    wheelbase: float
    wheel_radius: float = 0.05
    limits: Limits = Limits()
