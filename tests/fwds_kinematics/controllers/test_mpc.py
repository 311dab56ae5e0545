"""The model-predictive follower (controllers/mpc.py): no command past a limit before the
clip, the slot reached where the front-point law saturates, a plan that cannot be solved
handed to the fallback law and counted, one scenario at a time, and CasADi loaded only for
it."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from fwds_kinematics.batch import Formation, InitialState, SimResult, Timing, simulate
from fwds_kinematics.controllers import MPC_FALLBACK, ControllerName
from fwds_kinematics.controllers.mpc import MpcGains
from fwds_kinematics.follower import FollowerSpec, control, start
from fwds_kinematics.formation import Slot
from fwds_kinematics.integrate import rk4_step, saturate
from fwds_kinematics.leader import ConstantInputs, Profile
from fwds_kinematics.models import MODELS
from fwds_kinematics.obstacles import CircleObstacle, Obstacle, PolygonObstacle, nearest
from fwds_kinematics.prediction import predict
from fwds_kinematics.safety import Neighbour, SafetySpec, Surroundings, discs
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture
from tests.support.kinematics_support import follower_spec, formation_behind, leader_motion

TIGHT = Limits(max_speed=2.0, max_steer_rate=1.0, max_steer=math.radians(60.0))
"""Limits the front-point law runs into from the paper's start."""
DT = 0.02
LEADER_START = Posture.of(2.0, 1.0, math.radians(30.0), math.radians(5.74))
FOLLOWER_START = Posture.of(1.5, 1.5, math.radians(-15.0), math.radians(45.0))


def _follower(law: ControllerName, kind: ModelKind, **gains: float) -> FollowerSpec:
    spec = follower_spec(law, Slot(1.9, math.radians(-45.0)), kind)
    robot = dataclasses.replace(spec.robot, limits=TIGHT)
    controller = spec.controller if not gains else dataclasses.replace(
        spec.controller, gains=MpcGains(**gains))
    return dataclasses.replace(spec, robot=robot, controller=controller)


def _run(follower: FollowerSpec, duration: float = 8.0) -> tuple[Formation, SimResult]:
    formation = formation_behind(Profile((ConstantInputs(1.0, 0.0),)), (follower,),
                                 follower.robot.model)
    initial = InitialState(LEADER_START, (FOLLOWER_START,))
    return formation, simulate(formation, initial, Timing(DT, duration))


@pytest.mark.parametrize("kind", list(ModelKind))
def test_the_planner_reaches_its_slot_within_its_limits_where_front_point_saturates(
        kind: ModelKind) -> None:
    _, closed_form = _run(_follower(ControllerName.FRONT_POINT, kind))
    assert np.any(closed_form.followers[0].car.saturated)
    _, planned = _run(_follower(ControllerName.MPC, kind))
    trace = planned.followers[0]
    assert not np.any(trace.car.saturated)  # no command past a limit, nor the steering stop
    command = trace.car.command
    assert np.all(np.abs(command.nu) < TIGHT.max_speed)
    assert np.all(np.abs(command.omega) < TIGHT.max_steer_rate)
    assert np.all(np.abs(trace.car.posture.phi) <= TIGHT.max_steer)
    settled = planned.time >= 5.0
    assert float(np.max(trace.position_error[settled])) < 0.01
    assert not np.any(trace.car.jammed)


def test_each_command_is_its_own_clip_so_the_limits_never_act() -> None:
    formation, result = _run(_follower(ControllerName.MPC, ModelKind.FWDS), 3.0)
    car = result.followers[0].car
    clipped = saturate(car.command, car.posture.phi, formation.followers[0].robot.limits, DT)
    np.testing.assert_array_equal(clipped.command.nu, car.command.nu)
    np.testing.assert_array_equal(clipped.command.omega, car.command.omega)


def test_a_plan_that_cannot_be_solved_falls_back_to_the_named_law_and_is_counted() -> None:
    planner = _follower(ControllerName.MPC, ModelKind.FWDS, max_iter=1.0)
    fallback = _follower(MPC_FALLBACK, ModelKind.FWDS)
    leader = leader_motion(LEADER_START, 1.0, 0.0)
    memory, its_memory = (start(spec, leader, FOLLOWER_START) for spec in (planner, fallback))
    for step in range(3):
        command, memory, report = control(planner, memory, leader, FOLLOWER_START, DT)
        expected, its_memory, _ = control(fallback, its_memory, leader, FOLLOWER_START, DT)
        assert bool(report.fell_back) and math.isfinite(float(report.solve_time))
        assert memory.plan.fallbacks == step + 1 and memory.plan.inputs is None
        assert (float(command.nu), float(command.omega)) == (float(expected.nu),
                                                             float(expected.omega))


def test_a_solve_past_its_wall_time_budget_falls_back_and_is_counted() -> None:
    planner = _follower(ControllerName.MPC, ModelKind.FWDS)
    leader = leader_motion(LEADER_START, 1.0, 0.0)
    memory = start(planner, leader, FOLLOWER_START)
    _, memory, report = control(planner, memory, leader, FOLLOWER_START, DT, budget=1e-7)
    assert bool(report.fell_back) and memory.plan.fallbacks == 1
    _, memory, report = control(planner, memory, leader, FOLLOWER_START, DT, budget=1.0)
    assert not bool(report.fell_back) and memory.plan.fallbacks == 1


def test_a_solved_step_says_it_did_not_fall_back_and_keeps_its_plan() -> None:
    planner = _follower(ControllerName.MPC, ModelKind.FWDS)
    leader = leader_motion(LEADER_START, 1.0, 0.0)
    memory = start(planner, leader, FOLLOWER_START)
    _, memory, report = control(planner, memory, leader, FOLLOWER_START, DT)
    assert not bool(report.fell_back) and float(report.solve_time) > 0.0
    assert memory.plan.inputs is not None
    assert memory.plan.inputs.shape == (2, MpcGains().steps)
    assert memory.plan.fallbacks == 0


def test_a_sample_between_control_steps_reports_no_solve_of_its_own() -> None:
    follower = _follower(ControllerName.MPC, ModelKind.FWDS)
    formation = formation_behind(Profile((ConstantInputs(1.0, 0.0),)), (follower,),
                                 follower.robot.model)
    result = simulate(formation, InitialState(LEADER_START, (FOLLOWER_START,)),
                      Timing(DT, 0.6, control_every=3))
    planner = result.followers[0].planner
    assert planner is not None
    solved = np.isfinite(planner.solve_time)
    np.testing.assert_array_equal(solved, np.arange(solved.size) % 3 == 0)


SAFETY = SafetySpec(margin=0.1)
AHEAD = Posture.of(0.0, 0.0, 0.0, 0.0)
"""A follower whose slot lies 4 m straight ahead, past what the scenes below put between."""


def _plan(around: Surroundings | None, kind: ModelKind = ModelKind.FWDS) -> list[Posture]:
    """The postures at the knots of the first plan towards the slot ahead, around ``around``."""
    planner = _follower(ControllerName.MPC, kind)
    leader = leader_motion(Posture.of(4.0 + 1.9 * math.cos(math.radians(-45.0)),
                                      1.9 * math.sin(math.radians(-45.0)), 0.0, 0.0), 0.0, 0.0)
    memory = start(planner, leader, AHEAD)
    _, memory, report = control(planner, memory, leader, AHEAD, DT, around=around)
    assert not bool(report.fell_back) and memory.plan.inputs is not None
    gains = MpcGains()
    posture, knots = AHEAD, []
    for nu, omega in memory.plan.inputs.T:
        posture = rk4_step(MODELS[kind], posture, DriveInput.of(nu, omega),
                           planner.robot.wheelbase, gains.step)
        knots.append(posture)
    return knots


def _clearance(obstacle: Obstacle, knots: list[Posture]) -> float:
    """The least distance (m) from the car's discs to ``obstacle`` beyond their radii."""
    robot = _follower(ControllerName.MPC, ModelKind.FWDS).robot
    return min(nearest(obstacle, disc.x, disc.y)[2] - disc.radius
               for knot in knots for disc in discs(robot, knot, SAFETY.lookahead))


@pytest.mark.parametrize("obstacle", [CircleObstacle(2.0, 0.05, 0.4), PolygonObstacle(
    ((1.8, -0.3), (2.4, -0.3), (2.4, 0.4), (1.8, 0.4)))], ids=["circle", "polygon"])
def test_a_plan_goes_round_an_obstacle_in_its_way_by_the_margin(obstacle: Obstacle) -> None:
    assert _clearance(obstacle, _plan(None)) < 0.0  # straight through it, unconstrained
    kept = _clearance(obstacle, _plan(Surroundings(SAFETY, (), (obstacle,))))
    assert kept >= SAFETY.margin - 1e-6


def test_a_plan_keeps_clear_of_another_robots_predicted_path_by_the_margin() -> None:
    robot = _follower(ControllerName.MPC, ModelKind.FWDS).robot
    # Crossing the follower's way from its right, 2 m ahead, at 1 m/s.
    crossing = leader_motion(Posture.of(2.0, -1.5, math.pi / 2, 0.0), 1.0, 0.0)
    neighbour = Neighbour("crossing", robot, crossing, 0.5)

    def closest(knots: list[Posture]) -> float:
        gains, other, least = MpcGains(), crossing, math.inf
        for knot in knots:
            other = predict(other, gains.step, gains.step)
            for a in discs(robot, knot, SAFETY.lookahead):
                for b in discs(robot, other.posture, SAFETY.lookahead):
                    least = min(least, math.hypot(a.x - b.x, a.y - b.y) - a.radius - b.radius)
        return least

    assert closest(_plan(None)) < 0.0
    assert closest(_plan(Surroundings(SAFETY, (neighbour,)))) >= SAFETY.margin - 1e-6


def test_the_planner_refuses_a_batch_of_scenarios() -> None:
    planner = _follower(ControllerName.MPC, ModelKind.FWDS)
    leader = leader_motion(LEADER_START, 1.0, 0.0)
    batch = Posture(np.array([1.5, 1.0]), np.array([1.5, 1.0]), np.zeros(2), np.zeros(2))
    memory = start(planner, leader, batch)
    with pytest.raises(ValueError, match="one scenario at a time"):
        control(planner, memory, leader, batch, DT)


def test_whole_numbers_of_steps_and_iterations_are_taken_from_any_number() -> None:
    gains = MpcGains(horizon=12.4, max_iter=0.2)
    assert (gains.steps, gains.iterations) == (12, 1)


_IMPORTS = """
import math, sys
from tests.fwds_kinematics.controllers.test_mpc import _follower, _run
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.state import ModelKind
_run(_follower(ControllerName.FRONT_POINT, ModelKind.FWDS), 0.1)
before = "casadi" in sys.modules
_run(_follower(ControllerName.MPC, ModelKind.FWDS), 0.1)
print(before, "casadi" in sys.modules)
"""


def test_casadi_is_loaded_by_the_first_mpc_follower_and_never_by_the_other_laws() -> None:
    done = subprocess.run([sys.executable, "-c", _IMPORTS], capture_output=True, text=True,
                          check=True)
    assert done.stdout.split() == ["False", "True"]
