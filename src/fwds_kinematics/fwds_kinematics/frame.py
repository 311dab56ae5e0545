"""Frame rotation for the chained form (docs/math.md, "The chain in a rotated frame").

The chain needs ``|theta| < 90 deg``; a follower on a circle crosses ``cos theta = 0`` every
quarter turn. The chain is therefore computed in a frame rotated by ``beta`` (the same for the
follower and its reference): ``x' = R(-beta) x``, ``theta' = theta - beta``. ``nu`` and
``omega`` do not depend on ``beta``. :func:`choose_frame` re-chooses ``beta`` as the circular
mean of ``theta`` and ``theta_d`` when either leaves a ±45 deg window around it (hysteresis).
When the two headings are so far apart that no frame holds both within 45 deg, the window widens
to half their difference plus a margin (at most 85 deg), so the frame does not chatter from
step to step.
"""

from __future__ import annotations

import numpy as np

from fwds_kinematics.angles import circular_mean, wrap
from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.state import Posture

SWITCH_WINDOW = float(np.deg2rad(45.0))
"""Half-width (rad) of the window around ``beta`` that ``theta`` and ``theta_d`` must stay in."""

SWITCH_MARGIN = float(np.deg2rad(10.0))
"""Margin (rad) over half the heading difference when that exceeds the window."""

MAX_WINDOW = float(np.deg2rad(85.0))
"""The widened window never reaches the chain's singularity at 90 deg."""


def rotate(posture: Posture, beta: FloatArray) -> Posture:
    """Express ``posture`` in the frame rotated by ``beta`` (rad) about the origin."""
    c, s = np.cos(beta), np.sin(beta)
    return Posture(c * posture.x + s * posture.y, -s * posture.x + c * posture.y,
                   wrap(posture.theta - beta), posture.phi)


def choose_frame(
    beta: FloatArray, theta: FloatArray, theta_d: FloatArray
) -> tuple[FloatArray, BoolArray]:
    """The frame angle to use now and where it changed."""
    widened = 0.5 * np.abs(wrap(theta - theta_d)) + SWITCH_MARGIN
    window = np.clip(widened, SWITCH_WINDOW, MAX_WINDOW)
    outside = (np.abs(wrap(theta - beta)) > window) | (np.abs(wrap(theta_d - beta)) > window)
    new_beta = np.where(outside, circular_mean(theta, theta_d), beta)
    # Headings over 170 deg apart fit no window: the frame is then re-chosen each step, which
    # is no switch when it lands where it was.
    return new_beta, np.asarray(outside & (new_beta != beta))
