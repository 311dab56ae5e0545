"""Fixed-step integration of a car with zero-order-hold inputs, and its actuator limits.

:func:`advance` is the one place a car moves, in the batch simulator and in the car node alike:
saturate the command (``|nu|``, ``|omega|``, and ``omega`` so that ``|phi|`` stays within its
limit over the step), decide jamming at the start of the step, then one classical RK4 step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.models import MODELS, CarModel
from fwds_kinematics.state import DriveInput, Limits, Posture, RobotParams


def rk4_step(
    model: CarModel, posture: Posture, command: DriveInput, wheelbase: float, dt: float,
    moving: FloatArray | float = 1.0,
) -> Posture:
    """One RK4 step of length ``dt`` (s) with the inputs held constant (zero-order hold).

    ``moving`` (0 or 1 per robot) scales the rates of x, y and theta: 0 freezes a jammed car's
    body while its steering still turns.
    """
    nu, omega = command.nu, command.omega

    def rates(theta: FloatArray, phi: FloatArray) -> tuple[FloatArray, ...]:
        dx, dy, dth, dph = model.derivative(theta, phi, nu, omega, wheelbase)
        return dx * moving, dy * moving, dth * moving, dph

    th0, ph0 = posture.theta, posture.phi
    k1 = rates(th0, ph0)
    k2 = rates(th0 + 0.5 * dt * k1[2], ph0 + 0.5 * dt * k1[3])
    k3 = rates(th0 + 0.5 * dt * k2[2], ph0 + 0.5 * dt * k2[3])
    k4 = rates(th0 + dt * k3[2], ph0 + dt * k3[3])
    incr = [dt / 6.0 * (a + 2.0 * b + 2.0 * c + e)
            for a, b, c, e in zip(k1, k2, k3, k4, strict=True)]
    return Posture(posture.x + incr[0], posture.y + incr[1], th0 + incr[2], ph0 + incr[3])


@dataclass(frozen=True)
class Saturated:
    """A command after the limits, and where a limit cut it."""

    command: DriveInput
    saturated: BoolArray


def saturate(command: DriveInput, phi: FloatArray, limits: Limits, dt: float) -> Saturated:
    """Clip ``nu`` and ``omega`` to their limits and stop ``phi`` at ``±max_steer`` within ``dt``.

    A non-finite command is replaced by a stop (zero), never integrated.
    """
    finite = np.isfinite(command.nu) & np.isfinite(command.omega)
    nu_in = np.where(finite, command.nu, 0.0)
    omega_in = np.where(finite, command.omega, 0.0)
    nu = np.clip(nu_in, -limits.max_speed, limits.max_speed)
    # The steering stop first, the rate limit last: from a posture already past the stop, the
    # rate limit (an actuator's) still holds while the steering returns.
    omega = np.clip(omega_in, (-limits.max_steer - phi) / dt, (limits.max_steer - phi) / dt)
    omega = np.clip(omega, -limits.max_steer_rate, limits.max_steer_rate)
    cut = (nu != nu_in) | (np.abs(omega - omega_in) > 1e-12) | ~finite
    return Saturated(DriveInput(nu, omega), np.asarray(cut, dtype=np.bool_))


@dataclass(frozen=True)
class CarStep:
    """The result of :func:`advance`: the new posture, the input applied, and what happened."""

    posture: Posture
    applied: DriveInput
    saturated: BoolArray
    jammed: BoolArray


def advance(robot: RobotParams, posture: Posture, command: DriveInput, dt: float) -> CarStep:
    """Move one car (or a batch of cars sharing ``robot``) by ``dt`` (s) under ``command``."""
    model = MODELS[robot.model]
    limited = saturate(command, posture.phi, robot.limits, dt)
    jam = model.jammed(posture.phi, limited.command.nu, robot.limits.jam_angle)
    moving = np.where(jam, 0.0, 1.0)
    new = rk4_step(model, posture, limited.command, robot.wheelbase, dt, moving)
    return CarStep(new, limited.command, limited.saturated, jam)
