"""Leader motion profiles: what the leader's driver commands at time ``t``.

Two kinds of profile:

- input profiles give the car's inputs directly (``nu``, ``omega``): the paper's simulation
  drives constant inputs (docs/math.md: with a constant steering *rate* it spirals inwards);
- path profiles give the front point's speed ``V(t)`` (m/s) and its path direction's rate
  ``psi'(t)`` (rad/s); the driver steers with ``omega = psi' - V sin(phi) / d``, which makes the
  front point follow the path whatever ``phi`` is (``psi' = theta' + phi'``), while ``phi``
  settles as a trailer on ``asin(d kappa)``. Held over a step of ``dt``, ``omega`` also moves
  ``theta'``; dividing by ``1 + s dt / 2`` (``s = d(theta')/d(phi)``) makes the step's mean
  ``psi'`` the profile's to second order.

Shapes: a circle (``psi' = ±V / R``), a straight line (``psi' = 0``), a figure-eight
(``psi(t) = psi_0 + A (1 - cos(2 pi t / T)) / 2`` with ``A = 2 j_0``, ``j_0`` the first zero of
the Bessel function J0, which makes the path close on itself), and piecewise sequences of them.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.chains import broadcast_motion
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.integrate import Saturated, saturate
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import DriveInput, Limits, Posture, RobotParams

BESSEL_J0_FIRST_ZERO = 2.404825557695773
"""First positive zero of J0: a heading swing of twice this closes the figure-eight."""


class Turn(enum.Enum):
    """Direction of a circle, seen from above (REP 103: z up)."""

    LEFT = "left"
    """Counter-clockwise."""
    RIGHT = "right"
    """Clockwise."""


@dataclass(frozen=True)
class ConstantInputs:
    """Hold ``nu`` (m/s) and ``omega`` (rad/s) for ``duration`` seconds."""

    nu: float
    omega: float
    duration: float = float("inf")


@dataclass(frozen=True)
class Circle:
    """Drive the front point round a circle of ``radius`` (m) at ``speed`` (m/s)."""

    speed: float
    radius: float
    turn: Turn = Turn.LEFT
    duration: float = float("inf")


@dataclass(frozen=True)
class Straight:
    """Drive the front point straight on at ``speed`` (m/s)."""

    speed: float
    duration: float = float("inf")


@dataclass(frozen=True)
class FigureEight:
    """A closed figure-eight at ``speed`` (m/s), one full eight every ``period`` (s)."""

    speed: float
    period: float
    duration: float = float("inf")


Segment = ConstantInputs | Circle | Straight | FigureEight


@dataclass(frozen=True)
class Profile:
    """Segments driven one after the other; the last one lasts until the run ends."""

    segments: tuple[Segment, ...]

    def segment_at(self, t: float) -> tuple[Segment, float]:
        """The segment active at ``t`` (s) and the time since it began."""
        start = 0.0
        for segment in self.segments[:-1]:
            if t < start + segment.duration:
                return segment, t - start
            start += segment.duration
        return self.segments[-1], t - start


def path_rate(segment: Circle | Straight | FigureEight, elapsed: float) -> tuple[float, float]:
    """``(V, psi')`` of a path segment ``elapsed`` seconds after it began."""
    if isinstance(segment, Circle):
        sign = 1.0 if segment.turn is Turn.LEFT else -1.0
        return segment.speed, sign * segment.speed / segment.radius
    if isinstance(segment, Straight):
        return segment.speed, 0.0
    rate = 2.0 * np.pi / segment.period
    return segment.speed, float(BESSEL_J0_FIRST_ZERO * rate * np.sin(rate * elapsed))


def leader_input(
    profile: Profile, robot: RobotParams, posture: Posture, t: float, dt: float
) -> DriveInput:
    """The leader's command at time ``t`` (s), held for ``dt`` (s), before actuator limits."""
    segment, elapsed = profile.segment_at(t)
    if isinstance(segment, ConstantInputs):
        return DriveInput.of(segment.nu, segment.omega)
    speed, psi_rate = path_rate(segment, elapsed)
    model = MODELS[robot.model]
    nu = model.drive_speed(np.asarray(speed, dtype=np.float64), posture.phi)
    slope = model.yaw_rate_slope(nu, posture.phi, robot.wheelbase)
    omega: FloatArray = (psi_rate - speed * np.sin(posture.phi) / robot.wheelbase) / (
        1.0 + 0.5 * dt * slope)
    return DriveInput.of(nu, omega)


@dataclass(frozen=True)
class LeaderStep:
    """The leader driver's output for one step: the command (after limits, as the car will apply
    it), what the followers are told, and whether a limit cut it or the car is jammed."""

    command: DriveInput
    motion: LeaderMotion
    saturated: BoolArray
    jammed: BoolArray


def drive(profile: Profile, robot: RobotParams, posture: Posture, t: float, dt: float,
          limit: Callable[[DriveInput, FloatArray, Limits, float], Saturated] = saturate
          ) -> LeaderStep:
    """The leader driver's step at ``t`` (s): command its car and describe its motion.

    The car applies the same limits again (they are idempotent), so the broadcast inputs are the
    ones it integrates. A jammed leader stands still whatever its wheels do, and followers are
    told so. ``limit`` applies the limits: :func:`~fwds_kinematics.integrate.saturate`, or a
    node's compiled equal of it (:class:`fwds_kinematics.compiled.engine.Stepper`).
    """
    model = MODELS[robot.model]
    wanted = leader_input(profile, robot, posture, t, dt)
    limited = limit(wanted, posture.phi, robot.limits, dt)
    command = limited.command
    jammed = model.jammed(posture.phi, command.nu, robot.limits.jam_angle)
    return LeaderStep(command, broadcast_motion(robot, posture, command), limited.saturated,
                      jammed)
