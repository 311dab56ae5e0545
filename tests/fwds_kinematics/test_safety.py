"""The safety filter (safety.py, obstacles.py): the discs' velocities by finite differences,
the command unchanged when nothing is near, every barrier kept by the command it returns
(random scenes, property-based), a car driven at a wall stopping at the margin, and a
head-on pair passing without a deadlock."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.batch import Formation, InitialState, LeaderSpec, Timing, simulate
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.integrate import advance
from fwds_kinematics.leader import Profile, Straight
from fwds_kinematics.obstacles import CircleObstacle, PolygonObstacle, nearest
from fwds_kinematics.safety import (
    Neighbour,
    SafetySpec,
    disc_radius,
    discs,
    filter_command,
)
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from tests.support.kinematics_support import follower_spec

ROBOT = RobotParams(ModelKind.FWDS, 0.5)
SPEC = SafetySpec(margin=0.1, lookahead=0.1)
DT = 0.01


@pytest.mark.parametrize("kind", list(ModelKind))
def test_each_disc_moves_as_its_jacobian_says(kind: ModelKind) -> None:
    robot = RobotParams(kind, 0.5)
    posture = Posture.of(1.0, -2.0, 0.7, 0.4)
    nu, omega, h = 0.8, 0.6, 1e-6
    speed = float(np.asarray(nu) / (math.cos(0.4) if kind is ModelKind.CONVENTIONAL else 1.0))
    moved = advance(robot, posture, DriveInput.of(nu, omega), h).posture
    for before, after in zip(discs(robot, posture, 0.1), discs(robot, moved, 0.1),
                             strict=True):
        vx, vy = before.velocity(speed, omega)
        assert (after.x - before.x) / h == pytest.approx(vx, abs=1e-5)
        assert (after.y - before.y) / h == pytest.approx(vy, abs=1e-5)


def test_with_nothing_near_the_command_is_the_controllers() -> None:
    far = LeaderMotion(Posture.of(20.0, 20.0, 0.0, 0.0), np.asarray(1.0), np.asarray(0.0), 0.5)
    nominal = DriveInput.of(1.2, -0.4)
    done = filter_command(SPEC, ROBOT, Posture.of(0.0, 0.0, 0.0, 0.1), nominal,
                          [Neighbour("other", ROBOT, far, 0.5)],
                          [CircleObstacle(10.0, -10.0, 1.0)], DT)
    assert done.command == nominal and not done.active and not done.infeasible


def _posture(draw: st.DrawFn) -> Posture:
    return Posture.of(draw(st.floats(-4.0, 4.0)), draw(st.floats(-4.0, 4.0)),
                      draw(st.floats(-math.pi, math.pi)), draw(st.floats(-1.2, 1.2)))


@st.composite
def _scenes(draw: st.DrawFn) -> tuple[Posture, DriveInput, list[Neighbour]]:
    own = _posture(draw)
    neighbours = []
    for i in range(draw(st.integers(1, 4))):
        posture = _posture(draw)
        gap = min(math.hypot(a.x - b.x, a.y - b.y) - a.radius - b.radius
                  for a in discs(ROBOT, own, SPEC.lookahead)
                  for b in discs(ROBOT, posture, SPEC.lookahead))
        if gap > SPEC.margin:  # a scene the filter has kept so far
            motion = LeaderMotion(posture, np.asarray(draw(st.floats(-2.0, 2.0))),
                                  np.asarray(draw(st.floats(-2.0, 2.0))), ROBOT.wheelbase)
            neighbours.append(Neighbour(f"n{i}", ROBOT, motion, draw(st.sampled_from([0.0,
                                                                                       0.5]))))
    nominal = DriveInput.of(draw(st.floats(-3.0, 3.0)), draw(st.floats(-3.0, 3.0)))
    return own, nominal, neighbours


@settings(max_examples=200, deadline=None)
@given(_scenes())
def test_the_command_returned_keeps_every_barrier_in_random_scenes(
        scene: tuple[Posture, DriveInput, list[Neighbour]]) -> None:
    own, nominal, neighbours = scene
    done = filter_command(SPEC, ROBOT, own, nominal, neighbours, [], DT)
    if done.infeasible:
        assert done.command == DriveInput.of(0.0, 0.0)
        return
    speed, omega = float(done.command.nu), float(done.command.omega)
    assert abs(speed) <= ROBOT.limits.max_speed + 1e-9
    assert abs(omega) <= ROBOT.limits.max_steer_rate + 1e-9
    for other in neighbours:
        share = 1.0 - other.their_share
        for a in discs(ROBOT, own, SPEC.lookahead):
            for b in discs(ROBOT, other.motion.posture, SPEC.lookahead):
                dx, dy = a.x - b.x, a.y - b.y
                reach = math.hypot(dx, dy)
                h = reach - a.radius - b.radius - SPEC.margin
                vx, vy = a.velocity(speed, omega)
                bx, by = b.velocity(float(other.motion.speed), float(other.motion.omega))
                away = (dx * bx + dy * by) / reach
                credited = away if other.their_share == 0.0 else min(away, 0.0)
                rate = (dx * vx + dy * vy) / reach - credited
                assert rate >= -share * SPEC.gamma * h - 1e-7


def _driven_at(obstacle: CircleObstacle | PolygonObstacle) -> tuple[float, Posture]:
    """A follower whose slot lies beyond ``obstacle``: the least clearance of its discs, and
    where it ends."""
    follower = follower_spec(ControllerName.FRONT_POINT, Slot(1.9, 0.0))
    formation = Formation(LeaderSpec("leader", ROBOT, Profile((Straight(0.0),))), (follower,),
                          safety=SPEC, obstacles=(obstacle,))
    initial = InitialState(Posture.of(8.0, 0.0, 0.0, 0.0), (Posture.of(0.0, 0.0, 0.0, 0.0),))
    p = simulate(formation, initial, Timing(DT, 8.0)).followers[0].car.posture
    least = min(nearest(obstacle, disc.x, disc.y)[2] - disc.radius
                for k in range(p.x.size)
                for disc in discs(ROBOT, Posture(p.x[k], p.y[k], p.theta[k], p.phi[k]),
                                  SPEC.lookahead))
    return least, Posture(p.x[-1], p.y[-1], p.theta[-1], p.phi[-1])


@pytest.mark.parametrize("obstacle", [
    PolygonObstacle(((4.0, -3.0), (5.0, -3.0), (5.0, 3.0), (4.0, 3.0))),
    CircleObstacle(4.5, 0.0, 0.5)], ids=["wall", "post"])
def test_a_car_driven_at_an_obstacle_stops_at_the_margin(
        obstacle: CircleObstacle | PolygonObstacle) -> None:
    least, end = _driven_at(obstacle)
    assert least >= SPEC.margin - 1e-3
    if isinstance(obstacle, PolygonObstacle):
        # It came close: the wall, not a timid filter, stopped it.
        assert least < SPEC.margin + 0.1 and float(end.x) < 4.0


def test_head_on_followers_pass_each_other_and_reach_their_slots() -> None:
    # Each follower's slot is where the other starts: they meet head on.
    ahead, behind = Slot(1.9, math.radians(60.0)), Slot(1.9, math.radians(-60.0))
    followers = (dataclasses.replace(follower_spec(ControllerName.FRONT_POINT, ahead,
                                                   label="f1")),
                 dataclasses.replace(follower_spec(ControllerName.FRONT_POINT, behind,
                                                   label="f2")))
    formation = Formation(LeaderSpec("leader", ROBOT, Profile((Straight(0.5),))), followers,
                          safety=SPEC)
    initial = InitialState(Posture.of(0.0, 0.0, 0.0, 0.0), (
        Posture.of(-0.95, 1.65, -math.pi / 2, 0.0), Posture.of(-0.95, -1.65, math.pi / 2, 0.0)))
    result = simulate(formation, initial, Timing(DT, 30.0))
    a, b = (f.car.posture for f in result.followers)
    closest = min(math.hypot(p.x - q.x, p.y - q.y) - p.radius - q.radius
                  for k in range(a.x.size)
                  for p in discs(ROBOT, Posture(a.x[k], a.y[k], a.theta[k], a.phi[k]), 0.1)
                  for q in discs(ROBOT, Posture(b.x[k], b.y[k], b.theta[k], b.phi[k]), 0.1))
    assert closest >= SPEC.margin - 1e-3
    for trace in result.followers:
        assert float(trace.position_error[-1]) < 0.05
    assert disc_radius(ROBOT) == pytest.approx(math.hypot(0.25, 0.15))


def _stopped_short_of(widen: float) -> float:
    """How far apart (m, discs' least gap) a car driven straight at a standing robot, heard
    with ``widen``, comes to rest."""
    other = LeaderMotion(Posture.of(4.0, 0.0, 0.0, 0.0), np.asarray(0.0), np.asarray(0.0),
                         ROBOT.wheelbase)
    neighbour = Neighbour("other", ROBOT, other, 0.0, widen)
    posture = Posture.of(0.0, 0.0, 0.0, 0.0)
    for _ in range(int(8.0 / DT)):
        done = filter_command(SPEC, ROBOT, posture, DriveInput.of(1.0, 0.0), [neighbour], [], DT)
        posture = advance(ROBOT, posture, done.command, DT).posture
    return min(math.hypot(a.x - b.x, a.y - b.y) - a.radius - b.radius
               for a in discs(ROBOT, posture, SPEC.lookahead)
               for b in discs(ROBOT, other.posture, SPEC.lookahead))


@pytest.mark.parametrize("widen", [0.0, 0.3])
def test_a_stale_neighbour_is_kept_further_from_by_its_widening(widen: float) -> None:
    assert _stopped_short_of(widen) == pytest.approx(SPEC.margin + widen, abs=2e-3)
