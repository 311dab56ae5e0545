"""Delay compensation: the leader's motion predicted from a posture's stamp to the time a
follower uses it, by integrating the leader's model (eq. 4, or eq. 2 moved to the front point)
with the broadcast inputs held: the drive input (the front-point speed for an FWDS leader,
the rear speed for a conventional one) and the steering rate. RK4 in steps of at most ``dt``;
no actuator limits (the follower does not know the leader's). Times in s.
"""

from __future__ import annotations

import math

import numpy as np

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.integrate import rk4_step
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import DriveInput


def predict(leader: LeaderMotion, age: float, dt: float) -> LeaderMotion:
    """``leader``'s motion ``age`` (s) later, its inputs held; itself if ``age`` <= 0."""
    if not age > 0.0:
        return leader
    model = MODELS[leader.model]
    held = DriveInput(model.drive_speed(leader.speed, leader.posture.phi), leader.omega)
    steps = prediction_steps(age, dt)
    posture = leader.posture
    for _ in range(steps):
        posture = rk4_step(model, posture, held, leader.wheelbase, age / steps)
    return LeaderMotion(posture, np.asarray(model.front_speed(held.nu, posture.phi)),
                        leader.omega, leader.wheelbase, leader.model)


def prediction_steps(age: float, dt: float) -> int:
    """How many RK4 steps :func:`predict` takes over ``age``: of at most ``dt`` each."""
    return max(1, math.ceil(age / dt - 1e-9))
