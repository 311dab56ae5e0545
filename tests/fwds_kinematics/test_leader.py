"""Leader motion profiles (leader.py): the paths the driver's commands really produce."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.integrate import advance
from fwds_kinematics.leader import (
    Circle,
    ConstantInputs,
    FigureEight,
    Profile,
    Straight,
    Turn,
    drive,
    leader_input,
)
from fwds_kinematics.state import ModelKind, Posture, RobotParams
from tests.support.kinematics_support import WHEELBASE


def drive_profile(profile: Profile, kind: ModelKind, start: Posture, duration: float,
                  dt: float = 0.01) -> FloatArray:
    """Front-point postures (N + 1, 4) of the leader driven by its profile."""
    robot = RobotParams(kind, WHEELBASE)
    posture = start
    out = [posture.as_array()]
    for k in range(round(duration / dt)):
        step = advance(robot, posture, leader_input(profile, robot, posture, k * dt, dt), dt)
        assert not bool(step.jammed)
        posture = step.posture
        out.append(posture.as_array())
    return np.asarray(out, dtype=np.float64)


def circle_centre(start: Posture, radius: float, turn: Turn) -> tuple[float, float]:
    """Centre of the circle tangent to the front point's initial direction of motion."""
    psi = float(start.theta + start.phi)
    side = 1.0 if turn is Turn.LEFT else -1.0
    return (float(start.x) - side * radius * math.sin(psi),
            float(start.y) + side * radius * math.cos(psi))


@pytest.mark.parametrize("kind", list(ModelKind))
@pytest.mark.parametrize("turn", list(Turn))
def test_circle_profile_keeps_the_front_point_on_its_circle(kind: ModelKind, turn: Turn) -> None:
    radius, speed = 10.0, 5.0
    # start in the steady steering of that circle
    side = 1.0 if turn is Turn.LEFT else -1.0
    start = Posture.of(1.0, 2.0, 0.3, side * math.asin(WHEELBASE / radius))
    duration = 13.0  # a little over a lap (12.57 s)
    q = drive_profile(Profile((Circle(speed, radius, turn),)), kind, start, duration)
    cx, cy = circle_centre(start, radius, turn)
    distance = np.hypot(q[:, 0] - cx, q[:, 1] - cy)
    assert float(np.max(np.abs(distance - radius))) < 1e-8
    # it goes round in the right sense at the right speed
    heading = np.unwrap(q[:, 2] + q[:, 3])
    assert math.isclose(float(heading[-1] - heading[0]), side * speed * duration / radius,
                        rel_tol=1e-9)


@pytest.mark.parametrize("kind", list(ModelKind))
def test_circle_profile_from_a_straight_wheel_converges_to_the_circle_as_dt_shrinks(
    kind: ModelKind,
) -> None:
    # The driver's omega = psi' - V sin(phi) / d is exact in continuous time only; held over a
    # step while phi settles, psi drifts by about V dt / (2 d) * (change of sin phi).
    radius, speed = 10.0, 5.0
    start = Posture.of(0.0, 0.0, 0.0, 0.0)
    cx, cy = circle_centre(start, radius, Turn.LEFT)
    drift = []
    for dt in (0.01, 0.001):
        q = drive_profile(Profile((Circle(speed, radius),)), kind, start, 2.0, dt)
        drift.append(float(np.max(np.abs(np.hypot(q[:, 0] - cx, q[:, 1] - cy) - radius))))
    assert drift[0] < 0.05
    assert drift[1] < 0.5 * drift[0]


@pytest.mark.parametrize("kind", list(ModelKind))
def test_straight_profile_drives_the_front_point_on_a_straight_line(kind: ModelKind) -> None:
    # Starting with the wheel turned (phi = 0.4), the driver must hold the front point's path
    # direction psi = 0.6 while the body lines up behind it. With the rate law held over each
    # 10 ms step, psi drifts by ~V dt / (2 d) * (sin 0.4 - sin 0) = 7.8 mrad: the car drives
    # a straight line 0.45 deg off, 7 cm aside after 10 m.
    start = Posture.of(0.0, 0.0, 0.2, 0.4)
    q = drive_profile(Profile((Straight(2.0),)), kind, start, 5.0)
    psi = 0.6
    across = -math.sin(psi) * q[:, 0] + math.cos(psi) * q[:, 1]
    along = math.cos(psi) * q[:, 0] + math.sin(psi) * q[:, 1]
    assert math.isclose(float(along[-1]), 10.0, rel_tol=1e-3)
    assert float(np.max(np.abs(across))) < 0.01
    # and the body lines up behind it as a trailer
    assert abs(float(q[-1, 3])) < 1e-3


def _segments_cross(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    """Whether segments a-b and c-d properly intersect (broadcast over leading axes)."""

    def orient(p: FloatArray, q: FloatArray, r: FloatArray) -> FloatArray:
        return np.asarray((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                          - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))

    return np.asarray((orient(a, b, c) * orient(a, b, d) < 0.0)
                      & (orient(c, d, a) * orient(c, d, b) < 0.0))


@pytest.mark.parametrize("kind", list(ModelKind))
def test_figure_eight_closes_after_one_period_and_crosses_itself(kind: ModelKind) -> None:
    period = 20.0
    start = Posture.of(1.0, -1.0, 0.5, 0.0)
    q = drive_profile(Profile((FigureEight(2.0, period),)), kind, start, period)
    size = float(np.max(np.hypot(q[:, 0] - q[0, 0], q[:, 1] - q[0, 1])))
    assert size > 5.0
    assert math.hypot(float(q[-1, 0] - q[0, 0]), float(q[-1, 1] - q[0, 1])) < 0.01
    # the path direction returns too
    psi = q[:, 2] + q[:, 3]
    assert abs(math.remainder(float(psi[-1] - psi[0]), 2.0 * math.pi)) < 0.01
    # self-intersection: some pair of non-adjacent path segments crosses
    pts = q[::10, :2]
    a, b = pts[:-1], pts[1:]
    n = len(a)
    crossings = _segments_cross(a[:, None], b[:, None], a[None, :], b[None, :])
    i, j = np.nonzero(crossings)
    away = np.abs(i - j) > 2
    # ignore the seam where the closed path meets its own start
    away &= ~((np.minimum(i, j) < 3) & (np.maximum(i, j) > n - 4))
    assert np.any(away)


def test_profile_runs_its_segments_one_after_the_other() -> None:
    first, second, last = Straight(1.0, 2.0), Circle(1.0, 3.0, duration=1.5), ConstantInputs(
        0.2, 0.1)
    profile = Profile((first, second, last))
    assert profile.segment_at(0.0) == (first, 0.0)
    assert profile.segment_at(1.99) == (first, 1.99)
    segment, elapsed = profile.segment_at(2.5)
    assert segment is second
    assert math.isclose(elapsed, 0.5)
    segment, elapsed = profile.segment_at(100.0)
    assert segment is last
    assert math.isclose(elapsed, 96.5)


@pytest.mark.parametrize("kind", list(ModelKind))
def test_constant_inputs_are_passed_through_unchanged(kind: ModelKind) -> None:
    robot = RobotParams(kind, WHEELBASE)
    command = leader_input(Profile((ConstantInputs(5.0, 0.01),)), robot,
                           Posture.of(2.0, 1.0, 0.5, 0.3), 7.0, 0.01)
    assert float(command.nu) == 5.0
    assert float(command.omega) == 0.01


@pytest.mark.parametrize("kind", list(ModelKind))
def test_path_profiles_command_the_front_point_speed_in_either_model(kind: ModelKind) -> None:
    robot = RobotParams(kind, WHEELBASE)
    posture = Posture.of(0.0, 0.0, 0.0, 0.6)
    q = drive_profile(Profile((Straight(1.5),)), kind, posture, 0.01, dt=0.01)
    moved = math.hypot(float(q[1, 0] - q[0, 0]), float(q[1, 1] - q[0, 1]))
    # (the conventional car's rear speed is held over the step while phi, hence
    # nu / cos(phi), changes: 1 % over this step)
    assert math.isclose(moved, 1.5 * 0.01, rel_tol=1e-2)
    batch = Posture.of(np.zeros(3), np.zeros(3), np.zeros(3), np.array([0.0, 0.3, -0.3]))
    command = leader_input(Profile((Circle(1.0, 2.0),)), robot, batch, 0.0, 0.01)
    assert command.nu.shape == (3,)
    assert command.omega.shape == (3,)


@pytest.mark.parametrize("kind", list(ModelKind))
def test_drive_broadcasts_the_inputs_the_car_really_applies(kind: ModelKind) -> None:
    robot = RobotParams(kind, WHEELBASE)
    posture = Posture.of(0.3, -0.2, 0.1, 0.5)
    for profile in (Profile((ConstantInputs(25.0, -30.0),)), Profile((Circle(2.0, 3.0),))):
        driven = drive(profile, robot, posture, 0.0, 0.01)
        step = advance(robot, posture, driven.command, 0.01)
        assert float(step.applied.nu) == float(driven.command.nu)
        assert float(step.applied.omega) == float(driven.command.omega)
        assert float(driven.motion.omega) == float(step.applied.omega)
        # the speed told to followers is the front point's speed the car then has
        moved = math.hypot(float(step.posture.x - posture.x), float(step.posture.y - posture.y))
        assert math.isclose(moved, abs(float(driven.motion.speed)) * 0.01, rel_tol=0.05)
    assert bool(drive(Profile((ConstantInputs(25.0, 0.0),)), robot, posture, 0.0,
                      0.01).saturated)


def test_drive_tells_followers_a_jammed_leader_stands_still() -> None:
    robot = RobotParams(ModelKind.CONVENTIONAL, WHEELBASE)
    posture = Posture.of(0.0, 0.0, 0.0, math.radians(86.0))
    driven = drive(Profile((ConstantInputs(1.0, 0.0),)), robot, posture, 0.0, 0.01)
    assert bool(driven.jammed)
    assert float(driven.motion.speed) == 0.0
    step = advance(robot, posture, driven.command, 0.01)
    assert bool(step.jammed)
    assert float(step.posture.x) == 0.0
