"""The FWDS car, eq. (4): the front wheel both drives and steers.

State ``(x, y, theta, phi)`` with ``(x, y)`` the front point (m), inputs ``nu`` the front
wheel's rolling speed (m/s) and ``omega`` the steering rate (rad/s), wheelbase ``d`` (m):

    x' = nu cos(theta + phi),  y' = nu sin(theta + phi),  theta' = nu sin(phi) / d,  phi' = omega.

``theta'`` stays below ``|nu| / d`` at any steering angle, so the car never jams (docs/math.md).
"""

from __future__ import annotations

import numpy as np

from fwds_kinematics.arrays import FloatArray


def derivative(
    theta: FloatArray, phi: FloatArray, nu: FloatArray, omega: FloatArray, wheelbase: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Eq. (4): the time derivative of the posture (x', y', theta', phi')."""
    psi = theta + phi
    return nu * np.cos(psi), nu * np.sin(psi), nu * np.sin(phi) / wheelbase, omega


def yaw_rate_slope(nu: FloatArray, phi: FloatArray, wheelbase: float) -> FloatArray:
    """d(theta')/d(phi) with ``nu`` held: ``nu cos(phi) / d`` (1/s per rad)."""
    slope: FloatArray = nu * np.cos(phi) / wheelbase
    return slope


def front_speed(nu: FloatArray, phi: FloatArray) -> FloatArray:
    """Speed of the front point (m/s): the driven front wheel's own speed."""
    del phi
    return nu


def front_speed_rate(speed: FloatArray, phi: FloatArray, omega: FloatArray) -> FloatArray:
    """d/dt of the front-point speed (m/s^2) at held drive and steering rate ``omega`` (rad/s):
    zero, the driven wheel is the front point's."""
    del phi, omega
    return np.zeros_like(speed)


def drive_speed(front_point_speed: FloatArray, phi: FloatArray) -> FloatArray:
    """Inverse of :func:`front_speed`: the wheel speed that moves the front point so fast."""
    del phi
    return front_point_speed
