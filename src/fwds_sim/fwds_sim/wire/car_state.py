"""What a car reports at one instant, which its odometry (:mod:`fwds_sim.wire.odometry`) and
joint states (:mod:`fwds_sim.wire.joint_states`) carry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fwds_kinematics.models import MODELS
from fwds_kinematics.state import DriveInput, Posture, RobotParams


@dataclass(frozen=True)
class CarState:
    """What a car reports at one instant (scalar fields).

    ``command`` is the input it holds (zero-order hold, after limits) and ``jammed`` whether it
    is jammed under it; together they give the front point's velocity. ``wheel_angle`` (rad) is
    the drive wheel's integrated angle.
    """

    posture: Posture
    command: DriveInput
    jammed: bool
    wheel_angle: float


def front_speed(robot: RobotParams, command: DriveInput, phi: float, jammed: bool) -> float:
    """Front-point speed ``V`` (m/s) under ``command`` at steering ``phi``; 0 when jammed (the
    body does not move, eq. (2) with the jam of integrate.advance)."""
    if jammed:
        return 0.0
    return float(MODELS[robot.model].front_speed(command.nu, np.asarray(phi)))
