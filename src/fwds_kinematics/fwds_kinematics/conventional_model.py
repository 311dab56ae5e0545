"""The conventional rear-drive car with passive steered front wheels, eq. (2).

Eq. (2) holds at the rear axle ``M``: ``x_r' = nu cos theta``, ``y_r' = nu sin theta``,
``theta' = nu tan(phi) / d``, ``phi' = omega``, with ``nu`` the rear wheels' speed (m/s). This
module states it for the front point (the project's common posture, ``x = x_r + d cos theta``):

    x' = nu cos(theta + phi) / cos(phi),  y' = nu sin(theta + phi) / cos(phi),
    theta' = nu tan(phi) / d,  phi' = omega.

As ``|phi| -> 90 deg`` the passive front wheel must roll at ``nu / cos(phi)`` and the yaw rate
diverges (tan 89 deg = 57: 115 rad/s per m/s at d = 0.5 m): the rear wheels push the
front wheel sideways and the car jams. :func:`jammed` says when; the integrator then stops the
car's motion while the steering may still turn (docs/math.md, "The conventional car, eq. (2)").
"""

from __future__ import annotations

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray


def derivative(
    theta: FloatArray, phi: FloatArray, nu: FloatArray, omega: FloatArray, wheelbase: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Eq. (2) moved to the front point: the time derivative of the posture."""
    front = nu / np.cos(phi)
    psi = theta + phi
    return front * np.cos(psi), front * np.sin(psi), nu * np.tan(phi) / wheelbase, omega


def yaw_rate_slope(nu: FloatArray, phi: FloatArray, wheelbase: float) -> FloatArray:
    """d(theta')/d(phi) with ``nu`` held: ``nu / (d cos^2 phi)`` (1/s per rad)."""
    slope: FloatArray = nu / (wheelbase * np.cos(phi) ** 2)
    return slope


def jammed(phi: FloatArray, nu: FloatArray, jam_angle: float) -> BoolArray:
    """True where drive is applied with the front wheel turned past ``jam_angle`` (rad)."""
    return np.asarray((np.abs(phi) >= jam_angle) & (nu != 0.0), dtype=np.bool_)


def front_speed(nu: FloatArray, phi: FloatArray) -> FloatArray:
    """Speed of the front point (m/s) for rear speed ``nu``."""
    return nu / np.cos(phi)


def front_speed_rate(speed: FloatArray, phi: FloatArray, omega: FloatArray) -> FloatArray:
    """d/dt of the front-point speed ``V = nu / cos(phi)`` (m/s^2) at held rear speed ``nu``
    while the steering turns at ``omega`` (rad/s): ``V tan(phi) omega``."""
    return speed * np.tan(phi) * omega


def drive_speed(front_point_speed: FloatArray, phi: FloatArray) -> FloatArray:
    """The rear speed (m/s) that moves the front point at ``front_point_speed``."""
    return front_point_speed * np.cos(phi)
