"""The safety filter: the command nearest a follower controller's that keeps its car clear of
the other robots and of the obstacles, a control barrier function (CBF) solved as a small QP.

**Discs.** A car (front point p, heading theta, steering phi, wheelbase d) is covered by two
discs of radius rho = hypot(max(d/2, o), w/2), o the overhang (the wheel radius) and w the
track: one at the rear axle r = p - d u(theta), one at the point lambda ahead of the front point
along the driven wheels, q = p + lambda u(psi), psi = theta + phi, widened by lambda. With the
inputs (V, omega) (V the front point's speed, omega the steering rate; eq. 4 in terms of V):

    r' = V cos(phi) u(theta),
    q' = V (u(psi) + (lambda sin(phi) / d) u_perp(psi)) + omega lambda u_perp(psi),

both linear in (V, omega), and q is fully actuated (the matrix has determinant lambda): the
filter can steer the front of the car away, not only brake (Wang, Ames and Egerstedt's
barrier certificates on a point ahead of a unicycle, moved to the point the FWDS car's driven,
steered wheels set).

**Barriers.** For a disc a of this car and a disc b of another robot (or an obstacle),
h = |c_a - c_b| - (R_a + R_b + margin) (m), and the filter asks h' >= -gamma h, h' the rate
along the unit vector from b to a: for the leader, which does not filter, all of it, b moving
as the leader's broadcast inputs say; for another follower, which filters too, half, b's
moving away (by its broadcast inputs) counted and its coming nearer left to its own filter (so
followers driving one behind another do not hold each other back, and two coming at each
other each answer for their own approach); an obstacle stands still (h from its nearest
point, :func:`fwds_kinematics.obstacles.nearest`). The QP: least
(V - V0)^2 + d^2 (omega - omega0)^2 within the car's limits (speed, steering rate, and the
steering angle reached over the step), solved by DAQP (imported when the filter runs). The
weight d^2, not the lambda^2 of q's own velocity, makes the filter brake before it swerves:
with lambda^2 two followers crossing slide along each other side by side and never part.
Without a command that keeps every barrier, the car stops (``infeasible``).

**Who yields.** A follower whose command the filter changes for longer than ``hold_time`` is
in separation hold; held and nearly stopped, it is in deadlock. In a deadlock between two
followers the one listed later yields: its nominal steering turns right (:func:`right_hand`)
until its hold clears, which breaks a head-on standoff the same way every time.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.models import MODELS
from fwds_kinematics.obstacles import Obstacle, nearest
from fwds_kinematics.state import DriveInput, Posture, RobotParams

PAIR_SHARE = 0.5
"""The share of a pair of followers' barrier each takes."""
CHANGED = 1e-6
"""A change of the command beyond this (m/s at the look-ahead point) is the filter acting."""
STOPPED_SHARE = 0.05
"""Held below this share of its top speed, a follower is in deadlock."""
TRACK_SHARE = 0.6
"""A car's track, unless it names one, as a share of its wheelbase."""


@dataclass(frozen=True)
class SafetySpec:
    """The filter's settings: the clearance ``margin`` (m) kept between footprint discs and
    from obstacles, the barrier rate ``gamma`` (1/s), the look-ahead ``lookahead`` (m) of the
    front disc, and ``hold_time`` (s) after which a held follower is reported (see the
    module); ``enabled`` False studies a scenario without the filter."""

    margin: float
    gamma: float = 2.0
    lookahead: float = 0.1
    hold_time: float = 2.0
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("margin", "gamma", "lookahead", "hold_time"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"SafetySpec.{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class Disc:
    """A disc covering part of a car: centre (m), radius (m), and the centre's velocity per
    unit ``V`` and per unit ``omega`` (``dv``, ``dw``: m/s per m/s, m/s per rad/s)."""

    x: float
    y: float
    radius: float
    dv: tuple[float, float]
    dw: tuple[float, float]

    def velocity(self, speed: float, omega: float) -> tuple[float, float]:
        """The centre's velocity (m/s) under front-point speed ``speed`` and ``omega``."""
        return (self.dv[0] * speed + self.dw[0] * omega, self.dv[1] * speed + self.dw[1] * omega)


def track(robot: RobotParams) -> float:
    """The car's track (m): :data:`TRACK_SHARE` of its wheelbase."""
    return TRACK_SHARE * robot.wheelbase


def disc_radius(robot: RobotParams) -> float:
    """rho: a disc at an axle covering its half of the footprint (m)."""
    return math.hypot(max(0.5 * robot.wheelbase, robot.wheel_radius), 0.5 * track(robot))


class Trigonometry(Protocol):
    """Where :func:`disc_centres` takes its cosine and sine from: :mod:`math` for floats,
    CasADi for the planner's symbols."""

    def cos(self, angle: Any, /) -> Any: ...

    def sin(self, angle: Any, /) -> Any: ...


def disc_centres(x: Any, y: Any, theta: Any, phi: Any, wheelbase: float, lookahead: float,
                 trig: Trigonometry = math) -> tuple[tuple[Any, Any], tuple[Any, Any]]:
    """The centres (m) of a car's front (look-ahead) and rear discs at the front-point
    posture ``(x, y, theta, phi)``: the point ``lookahead`` ahead of the front point along
    the wheels, and the rear axle."""
    psi = theta + phi
    return ((x + lookahead * trig.cos(psi), y + lookahead * trig.sin(psi)),
            (x - wheelbase * trig.cos(theta), y - wheelbase * trig.sin(theta)))


def discs(robot: RobotParams, posture: Posture, lookahead: float) -> tuple[Disc, Disc]:
    """The car's front (look-ahead) and rear discs at ``posture`` (see the module)."""
    theta, phi = float(posture.theta), float(posture.phi)
    d, rho = robot.wheelbase, disc_radius(robot)
    (fx, fy), (rx, ry) = disc_centres(float(posture.x), float(posture.y), theta, phi, d,
                                      lookahead)
    psi = theta + phi
    cp, sp, ct, st = math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta)
    turn = lookahead * math.sin(phi) / d
    front = Disc(fx, fy, rho + lookahead, (cp - turn * sp, sp + turn * cp),
                 (-lookahead * sp, lookahead * cp))
    rear = Disc(rx, ry, rho, (math.cos(phi) * ct, math.cos(phi) * st), (0.0, 0.0))
    return front, rear


@dataclass(frozen=True)
class Neighbour:
    """Another robot as a follower's filter sees it: its car, its motion (posture and
    inputs, from its broadcast), its share of each pair's barrier (0 for the leader, which
    does not filter), and how much wider (m) to keep from it (how far it can have moved
    since a posture that old: 0 for one that is current)."""

    name: str
    robot: RobotParams
    motion: LeaderMotion
    their_share: float
    widen: float = 0.0


@dataclass(frozen=True)
class Surroundings:
    """What a follower keeps clear of on a step: the filter's settings, the other robots as
    its filter hears them (predicted to now) and the scenario's obstacles. The filter answers
    for the step; the mpc planner (:mod:`fwds_kinematics.controllers.mpc`) plans clear of
    them over its horizon."""

    spec: SafetySpec
    neighbours: tuple[Neighbour, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()


@dataclass(frozen=True)
class Filtered:
    """The filter's answer: the command, whether it changed the nominal one, whether no
    command kept every barrier (then the car stops), and whom the tightest barrier is with
    (a neighbour's name, ``obstacle``, or "")."""

    command: DriveInput
    active: bool
    infeasible: bool
    binding: str


def right_hand(robot: RobotParams, nominal: DriveInput) -> DriveInput:
    """The nominal command turned right at the top steering rate (deadlock resolution)."""
    return DriveInput.of(float(nominal.nu), -robot.limits.max_steer_rate)


def filter_command(spec: SafetySpec, robot: RobotParams, posture: Posture,
                   nominal: DriveInput, neighbours: Sequence[Neighbour],
                   obstacles: Sequence[Obstacle], dt: float) -> Filtered:
    """The command nearest ``nominal`` keeping every barrier (see the module), over a step
    of ``dt`` (s)."""
    model = MODELS[robot.model]
    phi = float(posture.phi)
    speed0 = float(model.front_speed(np.asarray(float(nominal.nu)), np.asarray(phi)))
    omega0 = float(nominal.omega)
    rows: list[tuple[float, float, float, str]] = []  # a . (V, omega) >= b, with whom
    own = discs(robot, posture, spec.lookahead)
    for other in neighbours:
        theirs = discs(other.robot, other.motion.posture, spec.lookahead)
        speed, omega = float(other.motion.speed), float(other.motion.omega)
        for a in own:
            for b in theirs:
                dx, dy = a.x - b.x, a.y - b.y
                reach = max(math.hypot(dx, dy), 1e-9)
                ux, uy = dx / reach, dy / reach
                h = reach - (a.radius + b.radius + spec.margin + other.widen)
                # Its motion as it broadcast it: all of it for the leader, which does not
                # filter; for a follower only its moving away (its own filter answers for
                # its coming nearer).
                vx, vy = b.velocity(speed, omega)
                along = ux * vx + uy * vy
                rows.append((ux * a.dv[0] + uy * a.dv[1], ux * a.dw[0] + uy * a.dw[1],
                             -(1.0 - other.their_share) * spec.gamma * h
                             + (along if other.their_share == 0.0 else min(along, 0.0)),
                             other.name))
    for obstacle in obstacles:
        for a in own:
            px, py, signed = nearest(obstacle, a.x, a.y)
            dx, dy = a.x - px, a.y - py
            reach = max(math.hypot(dx, dy), 1e-9)
            # Inside, out towards the nearest edge.
            side = (1.0 if signed > 0.0 else -1.0) / reach
            h = signed - (a.radius + spec.margin)
            rows.append((side * (dx * a.dv[0] + dy * a.dv[1]),
                         side * (dx * a.dw[0] + dy * a.dw[1]), -spec.gamma * h, "obstacle"))
    top = abs(float(model.front_speed(np.asarray(robot.limits.max_speed), np.asarray(phi))))
    steer = robot.limits.max_steer
    omega_low = max(-robot.limits.max_steer_rate, (-steer - phi) / dt)
    omega_high = min(robot.limits.max_steer_rate, (steer - phi) / dt)
    weight = robot.wheelbase ** 2
    if all(a * speed0 + b * omega0 >= c for a, b, c, _ in rows):
        return Filtered(nominal, False, False, "")
    solved = _solve(speed0, omega0, weight, rows, (-top, top), (omega_low, omega_high))
    if solved is None:
        return Filtered(DriveInput.of(0.0, 0.0), True, True, _tightest(rows, 0.0, 0.0))
    speed, omega = solved
    nu = float(model.drive_speed(np.asarray(speed), np.asarray(phi)))
    changed = math.hypot(speed - speed0, spec.lookahead * (omega - omega0)) > CHANGED
    return Filtered(DriveInput.of(nu, omega), changed, False, _tightest(rows, speed, omega))


def _tightest(rows: list[tuple[float, float, float, str]], speed: float, omega: float) -> str:
    """Whom the barrier with the least slack at ``(speed, omega)`` is with."""
    if not rows:
        return ""
    return min(rows, key=lambda row: row[0] * speed + row[1] * omega - row[2])[3]


def _solve(speed0: float, omega0: float, weight: float,
           rows: list[tuple[float, float, float, str]], speeds: tuple[float, float],
           omegas: tuple[float, float]) -> tuple[float, float] | None:
    """The QP by DAQP: None if it has no solution."""
    import daqp

    hessian = np.array([[1.0, 0.0], [0.0, weight]])
    linear = -hessian @ np.array([speed0, omega0])
    matrix = np.array([[a, b] for a, b, _, _ in rows], dtype=np.float64).reshape(-1, 2)
    lower = np.array([speeds[0], omegas[0], *(c for _, _, c, _ in rows)])
    upper = np.array([speeds[1], omegas[1], *([1e30] * len(rows))])
    x, _, exitflag, _ = daqp.solve(hessian, linear, matrix, upper, lower,
                                   np.zeros(len(upper), dtype=np.int32))
    if exitflag < 1:
        return None
    return float(x[0]), float(x[1])


@dataclass(frozen=True)
class Guard:
    """A follower's filter from step to step: how long (s) the filter has been changing its
    command, and its last answer."""

    held: float = 0.0
    last: Filtered | None = None

    def hold(self, spec: SafetySpec) -> bool:
        """In separation hold: changed for longer than ``hold_time``."""
        return self.held > spec.hold_time

    def deadlock(self, spec: SafetySpec, robot: RobotParams) -> bool:
        """Held and nearly stopped."""
        return self.hold(spec) and self.last is not None and abs(float(
            self.last.command.nu)) < STOPPED_SHARE * robot.limits.max_speed


def guarded(guard: Guard, spec: SafetySpec, robot: RobotParams, posture: Posture,
            nominal: DriveInput, neighbours: Sequence[Neighbour],
            obstacles: Sequence[Obstacle], dt: float, later: Collection[str]
            ) -> tuple[Filtered, Guard]:
    """One step of a follower's filter: :func:`filter_command`, after turning the nominal
    command right (:func:`right_hand`) in a deadlock with anything but a follower of
    ``later`` (those listed after it, which yield to it instead)."""
    last = guard.last
    if last is not None and guard.deadlock(spec, robot) and last.binding not in later:
        nominal = right_hand(robot, nominal)
    done = filter_command(spec, robot, posture, nominal, neighbours, obstacles, dt)
    return done, Guard(guard.held + dt if done.active else 0.0, done)
