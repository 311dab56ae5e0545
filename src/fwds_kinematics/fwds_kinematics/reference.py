"""The feasible formation reference (docs/math.md, "The formation reference, eq. (11)").

The eq. (11) target point ``p_d`` is kept; the rest of the reference posture is derived so that
an FWDS car can follow it exactly:

    nu_d = |p_d'|,  psi_d = atan2(y_d', x_d'),  psi_d' = (x_d' y_d'' - y_d' x_d'') / nu_d^2,
    theta_d' = nu_d sin(psi_d - theta_d) / d      (a virtual trailer, integrated here),
    phi_d = psi_d - theta_d,  omega_d = psi_d' - nu_d sin(phi_d) / d.

The trailer starts at its steady state on the current curvature ``kappa = psi_d' / nu_d``:
``phi_d = asin(d kappa)``, which exists only where the target path's turning radius exceeds
``d`` (:class:`Feasibility` reports otherwise).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from fwds_kinematics.angles import wrap
from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.formation import (
    LeaderMotion,
    Slot,
    eq11_posture,
    target_derivatives,
    target_point,
)
from fwds_kinematics.state import Posture

MIN_REFERENCE_SPEED = 1e-3
"""Below this target speed (m/s) the path direction is undefined and held from the last step."""


class ReferenceKind(enum.Enum):
    """Which reference a follower tracks."""

    FEASIBLE = "feasible"
    """The eq. (11) point with a feasible heading and steering (this module)."""
    EQ11 = "eq11"
    """Eq. (11) as printed: the leader's heading, steering and inputs (not feasible)."""


@dataclass(frozen=True)
class Reference:
    """A reference posture with its inputs: front-point speed ``nu`` (m/s), steering rate
    ``omega`` (rad/s) and the path direction's rate ``psi_rate`` (rad/s)."""

    posture: Posture
    nu: FloatArray
    omega: FloatArray
    psi_rate: FloatArray


@dataclass(frozen=True)
class TrailerState:
    """The virtual trailer: its heading ``theta_d`` and the last path direction ``psi_d``."""

    theta_d: FloatArray
    psi_d: FloatArray


@dataclass(frozen=True)
class Feasibility:
    """Where the reference is not feasible for the follower, flag by flag."""

    inside_turning_radius: BoolArray
    """The target path turns tighter than the wheelbase allows (|d kappa| >= 1)."""
    steering_beyond_limit: BoolArray
    """|phi_d| exceeds the follower's steering limit (the reference nears 90 deg)."""
    stalled: BoolArray
    """The target's speed is below MIN_REFERENCE_SPEED: nothing to track along."""

    @property
    def infeasible(self) -> BoolArray:
        """Where the follower cannot follow the reference (a stalled target it can)."""
        return np.asarray(self.inside_turning_radius | self.steering_beyond_limit)

    @staticmethod
    def none(shape: tuple[int, ...]) -> Feasibility:
        """No problem anywhere in a batch of ``shape``."""
        clear = np.zeros(shape, dtype=np.bool_)
        return Feasibility(clear, clear, clear)

    def problems(self) -> list[str]:
        """Human-readable statements of what is wrong anywhere in the batch."""
        found = []
        if np.any(self.inside_turning_radius):
            found.append("target path turns inside the follower's minimum turning radius (d)")
        if np.any(self.steering_beyond_limit):
            found.append("reference steering angle beyond the follower's steering limit")
        if np.any(self.stalled):
            found.append("target speed near zero: the reference stalls")
        return found


@dataclass(frozen=True)
class _TargetPath:
    """The target point's path now: speed (m/s), direction (rad), their rates, curvature."""

    speed: FloatArray
    psi: FloatArray
    psi_rate: FloatArray
    speed_rate: FloatArray
    curvature: FloatArray
    moving: BoolArray


def _path(leader: LeaderMotion, slot: Slot) -> _TargetPath:
    dx, dy, ddx, ddy = target_derivatives(leader, slot)
    speed = np.hypot(dx, dy)
    moving = np.asarray(speed > MIN_REFERENCE_SPEED)
    safe = np.where(moving, speed, 1.0)
    psi_rate = np.where(moving, (dx * ddy - dy * ddx) / safe**2, 0.0)
    speed_rate = np.where(moving, (dx * ddx + dy * ddy) / safe, 0.0)
    return _TargetPath(speed, np.arctan2(dy, dx), psi_rate, speed_rate, psi_rate / safe, moving)


def start_trailer(leader: LeaderMotion, slot: Slot, wheelbase: float) -> TrailerState:
    """The trailer in steady state on the target path's current curvature."""
    path = _path(leader, slot)
    phi0 = np.arcsin(np.clip(wheelbase * path.curvature, -1.0, 1.0))
    psi = np.where(path.moving, path.psi, leader.posture.theta)
    return TrailerState(wrap(psi - phi0), psi)


def feasible_reference(
    leader: LeaderMotion, slot: Slot, trailer: TrailerState, wheelbase: float,
    max_steer: float, dt: float,
) -> tuple[Reference, TrailerState, Feasibility]:
    """The reference now, the trailer advanced by ``dt`` (s), and what is infeasible."""
    x_d, y_d = target_point(leader.posture, slot)
    path = _path(leader, slot)
    speed, psi_rate, speed_rate = path.speed, path.psi_rate, path.speed_rate
    psi = np.where(path.moving, path.psi, trailer.psi_d)
    theta_d = trailer.theta_d
    phi_d = wrap(psi - theta_d)
    omega_d = psi_rate - speed * np.sin(phi_d) / wheelbase
    reference = Reference(Posture(x_d, y_d, theta_d, phi_d), speed, omega_d, psi_rate)


    def trailer_rate(theta: FloatArray, s: float) -> FloatArray:
        # Path direction and speed are extrapolated linearly over the step (exact on a circle),
        # so the trailer is second-order accurate in the step.
        return (speed + speed_rate * s) * np.sin(psi + psi_rate * s - theta) / wheelbase

    k1 = trailer_rate(theta_d, 0.0)
    k2 = trailer_rate(theta_d + 0.5 * dt * k1, 0.5 * dt)
    k3 = trailer_rate(theta_d + 0.5 * dt * k2, 0.5 * dt)
    k4 = trailer_rate(theta_d + dt * k3, dt)
    next_theta = wrap(theta_d + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
    feasibility = Feasibility(
        np.asarray(np.abs(wheelbase * path.curvature) >= 1.0),
        np.asarray(np.abs(phi_d) > max_steer),
        np.asarray(~path.moving),
    )
    return reference, TrailerState(next_theta, psi), feasibility


def eq11_reference(leader: LeaderMotion, slot: Slot) -> Reference:
    """Eq. (11) as printed: heading, steering and inputs copied from the leader."""
    yaw_and_steer = leader.yaw_rate + leader.omega
    return Reference(eq11_posture(leader.posture, slot), leader.speed, leader.omega, yaw_and_steer)
