"""The formation target, eq. (11), and the tracking error, eq. (12).

A follower's slot is a desired distance ``l`` (m) and bearing ``varphi`` (rad) from the
leader's front point. Eq. (11) places its target at

    p_d = p_L - l (cos(theta_L + varphi), sin(theta_L + varphi)),
    theta_d = theta_L,  phi_d = phi_L.

(docs/math.md: that posture is not feasible while the leader turns; :mod:`reference` derives
a feasible one that keeps ``p_d``.) Eq. (12) writes ``E = p_d - p`` but lists ``p - p_d``; this
project uses ``E = p - p_d`` throughout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.angles import wrap
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import ModelKind, Posture


@dataclass(frozen=True)
class Slot:
    """A follower's place in the formation: distance ``l`` (m) and bearing ``varphi`` (rad),
    and their rates ``l'`` (m/s) and ``varphi'`` (rad/s) while the slot moves
    (:mod:`fwds_kinematics.reshape`; 0 for a slot that holds)."""

    distance: float | FloatArray
    bearing: float | FloatArray
    distance_rate: float | FloatArray = 0.0
    bearing_rate: float | FloatArray = 0.0


@dataclass(frozen=True)
class LeaderMotion:
    """What a follower knows of its leader: its posture, front-point speed ``speed`` (m/s),
    steering rate ``omega`` (rad/s), wheelbase (m) and model. The drive input is held over a
    step: the front-point speed too for an FWDS leader, not for a steering conventional one."""

    posture: Posture
    speed: FloatArray
    omega: FloatArray
    wheelbase: float
    model: ModelKind = ModelKind.FWDS

    @property
    def speed_rate(self) -> FloatArray:
        """V_L' (m/s^2) at the held drive input: 0 for FWDS, ``V tan(phi) omega`` for a
        conventional leader, whose front point is ``nu / cos(phi)`` fast."""
        return MODELS[self.model].front_speed_rate(self.speed, self.posture.phi, self.omega)

    @property
    def yaw_rate(self) -> FloatArray:
        """theta_L' = V_L sin(phi_L) / d_L (both models, in terms of the front-point speed)."""
        return self.speed * np.sin(self.posture.phi) / self.wheelbase


def target_point(leader: Posture, slot: Slot) -> tuple[FloatArray, FloatArray]:
    """Eq. (11): the follower's target point (m)."""
    angle = leader.theta + slot.bearing
    return leader.x - slot.distance * np.cos(angle), leader.y - slot.distance * np.sin(angle)


def slot_error(follower: Posture, leader: Posture, slot: Slot) -> FloatArray:
    """How far (m) ``follower`` is from its eq. (11) target point of ``leader``: its
    distance from its slot of where the leader really is, when ``leader`` is the truth."""
    x_d, y_d = target_point(leader, slot)
    return np.asarray(np.hypot(follower.x - x_d, follower.y - y_d))


def eq11_posture(leader: Posture, slot: Slot) -> Posture:
    """Eq. (11) as printed: the target point with the leader's heading and steering."""
    x_d, y_d = target_point(leader, slot)
    return Posture(x_d, y_d, leader.theta, leader.phi)


def target_derivatives(
    leader: LeaderMotion, slot: Slot
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(x_d', y_d', x_d'', y_d'')``: eq. (11) differentiated along the leader's motion and
    the slot's.

    With ``a = theta_L + varphi``, ``psi_L = theta_L + phi_L``, the leader's inputs and the
    slot's rates held (``l'' = varphi'' = 0``, as during a transition) and
    ``a' = theta_L' + varphi'``:
    ``p_d' = V_L u(psi_L) - l' u(a) - l a' u_perp(a)`` and
    ``p_d'' = V_L' u(psi_L) + V_L psi_L' u_perp(psi_L) - 2 l' a' u_perp(a) - l theta_L'' u_perp(a)
    + l a'^2 u(a)``, where ``theta_L'' = (V_L' sin(phi_L) + V_L cos(phi_L) omega_L) / d_L``,
    ``V_L'`` is :attr:`LeaderMotion.speed_rate`, ``u(a) = (cos a, sin a)`` and
    ``u_perp(a) = (-sin a, cos a)``. A slot that holds adds exact zeros.
    """
    p = leader.posture
    a = p.theta + slot.bearing
    psi = p.theta + p.phi
    yaw_rate = leader.yaw_rate
    speed_rate = leader.speed_rate
    yaw_accel = (speed_rate * np.sin(p.phi)
                 + leader.speed * np.cos(p.phi) * leader.omega) / leader.wheelbase
    psi_rate = yaw_rate + leader.omega
    ca, sa, cp, sp = np.cos(a), np.sin(a), np.cos(psi), np.sin(psi)
    l = slot.distance  # noqa: E741 - the paper's symbol
    stretch = slot.distance_rate
    turn = yaw_rate + slot.bearing_rate
    dx = leader.speed * cp - stretch * ca + l * turn * sa
    dy = leader.speed * sp - stretch * sa - l * turn * ca
    ddx = (speed_rate * cp - leader.speed * psi_rate * sp + 2.0 * stretch * turn * sa
           + l * yaw_accel * sa + l * turn**2 * ca)
    ddy = (speed_rate * sp + leader.speed * psi_rate * cp - 2.0 * stretch * turn * ca
           - l * yaw_accel * ca + l * turn**2 * sa)
    return dx, dy, ddx, ddy


def tracking_error(posture: Posture, desired: Posture) -> Posture:
    """Eq. (12) with one convention: ``E = p - p_d``, angles wrapped to [-pi, pi)."""
    return Posture(posture.x - desired.x, posture.y - desired.y,
                   wrap(posture.theta - desired.theta), wrap(posture.phi - desired.phi))


def position_error(posture: Posture, desired: Posture) -> FloatArray:
    """The paper's ``iota_e = sqrt(x_e^2 + y_e^2)`` (m)."""
    return np.hypot(posture.x - desired.x, posture.y - desired.y)
