"""Compiled formation reference and frame logic: eq. (11), its derivatives, the feasible
reference with its virtual trailer (docs/math.md, "The formation reference, eq. (11)"), eq. (11)
as printed, and the chain frame's rotation and hysteresis (docs/math.md, "The chain in a rotated
frame").

Operation for operation like :mod:`fwds_kinematics.formation`, :mod:`fwds_kinematics.reference`
and :mod:`fwds_kinematics.frame`. The leader's motion is ``(x, y, theta, phi)`` (m, rad), its
front-point speed ``V`` (m/s), steering rate ``omega`` (rad/s), wheelbase (m) and model code;
a slot is ``(l, varphi)`` (m, rad) with its rates ``(l', varphi')`` (m/s, rad/s).
"""

from __future__ import annotations

import math

from fwds_kinematics.both_engines import square
from fwds_kinematics.compiled.jit import kernel
from fwds_kinematics.compiled.kinematics import (
    circular_mean,
    clip,
    front_speed_rate,
    wrap,
)
from fwds_kinematics.frame import MAX_WINDOW, SWITCH_MARGIN, SWITCH_WINDOW
from fwds_kinematics.reference import MIN_REFERENCE_SPEED


@kernel
def target_point(x: float, y: float, theta: float, distance: float, bearing: float
                 ) -> tuple[float, float]:
    """Eq. (11): ``p_d = p_L - l (cos(theta_L + varphi), sin(theta_L + varphi))``."""
    angle = theta + bearing
    return x - distance * math.cos(angle), y - distance * math.sin(angle)


@kernel
def target_path(theta: float, phi: float, speed: float, omega: float, wheelbase: float,
                model: float, distance: float, bearing: float, distance_rate: float,
                bearing_rate: float, two: float, scalar: bool
                ) -> tuple[float, float, float, float, float, bool]:
    """The target point's path: ``(speed, psi, psi_rate, speed_rate, curvature, moving)``
    from eq. (11) differentiated along the leader's held inputs and the slot's rates."""
    a = theta + bearing
    psi_l = theta + phi
    yaw_rate = speed * math.sin(phi) / wheelbase
    speed_rate = front_speed_rate(model, speed, phi, omega)
    yaw_accel = (speed_rate * math.sin(phi) + speed * math.cos(phi) * omega) / wheelbase
    psi_rate_l = yaw_rate + omega
    ca, sa, cp, sp = math.cos(a), math.sin(a), math.cos(psi_l), math.sin(psi_l)
    l = distance  # noqa: E741 - the paper's symbol
    stretch = distance_rate
    turn = yaw_rate + bearing_rate
    turn_sq = square(turn, two, scalar)
    dx = speed * cp - stretch * ca + l * turn * sa
    dy = speed * sp - stretch * sa - l * turn * ca
    ddx = (speed_rate * cp - speed * psi_rate_l * sp + 2.0 * stretch * turn * sa
           + l * yaw_accel * sa + l * turn_sq * ca)
    ddy = (speed_rate * sp + speed * psi_rate_l * cp - 2.0 * stretch * turn * ca
           - l * yaw_accel * ca + l * turn_sq * sa)
    path_speed = math.hypot(dx, dy)
    moving = path_speed > MIN_REFERENCE_SPEED
    safe = path_speed if moving else 1.0
    psi_rate = (dx * ddy - dy * ddx) / (safe * safe) if moving else 0.0
    path_speed_rate = (dx * ddx + dy * ddy) / safe if moving else 0.0
    return (path_speed, math.atan2(dy, dx), psi_rate, path_speed_rate, psi_rate / safe,
            moving)


@kernel
def start_trailer(theta: float, phi: float, speed: float, omega: float, wheelbase: float,
                  model: float, distance: float, bearing: float, distance_rate: float,
                  bearing_rate: float, follower_wheelbase: float, two: float, scalar: bool
                  ) -> tuple[float, float]:
    """The trailer ``(theta_d, psi_d)`` in steady state on the target's current curvature."""
    _, psi, _, _, curvature, moving = target_path(theta, phi, speed, omega, wheelbase, model,
                                                  distance, bearing, distance_rate,
                                                  bearing_rate, two, scalar)
    phi0 = math.asin(clip(follower_wheelbase * curvature, -1.0, 1.0))
    psi_d = psi if moving else theta
    return wrap(psi_d - phi0), psi_d


@kernel
def _trailer_rate(theta: float, s: float, speed: float, speed_rate: float, psi: float,
                  psi_rate: float, wheelbase: float) -> float:
    return (speed + speed_rate * s) * math.sin(psi + psi_rate * s - theta) / wheelbase


@kernel
def feasible_reference(x: float, y: float, theta: float, phi: float, speed: float,
                       omega: float, wheelbase: float, model: float, distance: float,
                       bearing: float, distance_rate: float, bearing_rate: float,
                       theta_d: float, psi_d: float,
                       follower_wheelbase: float, max_steer: float, dt: float, two: float,
                       scalar: bool) -> tuple[float, float, float, float, float, float, float,
                                  float, float, bool, bool, bool]:
    """The feasible reference and the trailer advanced by ``dt`` (s), returned as
    ``(x_d, y_d, theta_d, phi_d, nu_d, omega_d, psi_rate, next_theta_d, next_psi_d,
    inside_turning_radius, steering_beyond_limit, stalled)``."""
    x_d, y_d = target_point(x, y, theta, distance, bearing)
    path_speed, path_psi, psi_rate, speed_rate, curvature, moving = target_path(
        theta, phi, speed, omega, wheelbase, model, distance, bearing, distance_rate,
        bearing_rate, two, scalar)
    d = follower_wheelbase
    psi = path_psi if moving else psi_d
    phi_d = wrap(psi - theta_d)
    omega_d = psi_rate - path_speed * math.sin(phi_d) / d
    h = 0.5 * dt
    k1 = _trailer_rate(theta_d, 0.0, path_speed, speed_rate, psi, psi_rate, d)
    k2 = _trailer_rate(theta_d + h * k1, h, path_speed, speed_rate, psi, psi_rate, d)
    k3 = _trailer_rate(theta_d + h * k2, h, path_speed, speed_rate, psi, psi_rate, d)
    k4 = _trailer_rate(theta_d + dt * k3, dt, path_speed, speed_rate, psi, psi_rate, d)
    next_theta = wrap(theta_d + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
    return (x_d, y_d, theta_d, phi_d, path_speed, omega_d, psi_rate, next_theta, psi,
            abs(d * curvature) >= 1.0, abs(phi_d) > max_steer, not moving)


@kernel
def rotate(x: float, y: float, theta: float, beta: float) -> tuple[float, float, float]:
    """A posture's ``(x, y, theta)`` in the frame rotated by ``beta`` (rad)."""
    c, s = math.cos(beta), math.sin(beta)
    return c * x + s * y, -s * x + c * y, wrap(theta - beta)


@kernel
def choose_frame(beta: float, theta: float, theta_d: float) -> tuple[float, bool]:
    """The frame angle to use now and whether it changed (the window's hysteresis)."""
    widened = 0.5 * abs(wrap(theta - theta_d)) + SWITCH_MARGIN
    window = clip(widened, SWITCH_WINDOW, MAX_WINDOW)
    outside = abs(wrap(theta - beta)) > window or abs(wrap(theta_d - beta)) > window
    new_beta = circular_mean(theta, theta_d) if outside else beta
    return new_beta, outside and new_beta != beta
