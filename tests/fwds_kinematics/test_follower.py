"""One follower's control step (follower.py), in closed loop and on its own."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fwds_kinematics.angles import wrap
from fwds_kinematics.batch import InitialState, Timing, simulate
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.controllers.paper import PaperGains
from fwds_kinematics.follower import FollowerSpec, control, start
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.frame import SWITCH_WINDOW
from fwds_kinematics.integrate import advance
from fwds_kinematics.leader import Circle, Profile, leader_input
from fwds_kinematics.reference import ReferenceKind
from fwds_kinematics.state import ModelKind, Posture
from tests.support.kinematics_support import (
    WHEELBASE,
    follower_spec,
    formation_behind,
    leader_motion,
)

CORRECTED = [ControllerName.CASCADE, ControllerName.FRONT_POINT, ControllerName.BACKSTEPPING]
TRIANGLE_SLOT = Slot(1.9, math.radians(-45.0))
START = InitialState(Posture.of(0.0, 0.0, 0.0, 0.0), (Posture.of(-1.5, 0.8, 0.1, 0.0),))


def circle_run(spec: FollowerSpec, duration: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """A 10 m circle at 5 m/s, the follower starting 0.57 m off its slot."""
    result = simulate(formation_behind(Profile((Circle(5.0, 10.0),)), (spec,)), START,
                      Timing(0.01, duration))
    return result.time, result.followers[0].position_error


@pytest.mark.parametrize("kind", list(ModelKind))
@pytest.mark.parametrize("name", CORRECTED)
def test_each_corrected_controller_converges_on_a_10_m_circle_at_5_m_s(
    name: ControllerName, kind: ModelKind
) -> None:
    time, error = circle_run(follower_spec(name, TRIANGLE_SLOT, kind))
    assert float(error[0]) > 0.5
    # under 5 cm within three seconds, and it stays there
    assert float(np.max(error[time >= 3.0])) < 0.05
    assert float(np.max(error[time >= 8.0])) < 0.005


def test_tracking_eq11_as_printed_leaves_a_large_error_where_the_feasible_reference_does_not(
) -> None:
    late = {}
    for reference in ReferenceKind:
        spec = follower_spec(ControllerName.FRONT_POINT, TRIANGLE_SLOT, reference=reference)
        result = simulate(formation_behind(Profile((Circle(2.0, 3.0),)), (spec,)), START,
                          Timing(0.01, 12.0))
        late[reference] = float(np.min(result.followers[0].position_error[result.time >= 8.0]))
    assert late[ReferenceKind.EQ11] > 0.3
    assert late[ReferenceKind.FEASIBLE] < 0.01


@pytest.mark.parametrize("name", [ControllerName.CASCADE, ControllerName.BACKSTEPPING])
def test_the_chain_frame_keeps_both_headings_inside_the_window_while_circling(
    name: ControllerName,
) -> None:
    spec = follower_spec(name, TRIANGLE_SLOT)
    robot = spec.robot
    profile = Profile((Circle(5.0, 10.0),))
    leader = Posture.of(0.0, 0.0, 0.0, 0.0)
    follower = Posture.of(-1.5, 0.8, 0.1, 0.0)
    dt = 0.01
    memory = None
    worst = 0.0
    for k in range(1300):  # more than a full lap: theta crosses +-90 deg four times
        step = advance(robot, leader, leader_input(profile, robot, leader, k * dt, dt), dt)
        motion = LeaderMotion(leader, step.applied.nu, step.applied.omega, WHEELBASE)
        if memory is None:
            memory = start(spec, motion, follower)
        command, memory, report = control(spec, memory, motion, follower, dt)
        worst = max(worst, abs(float(wrap(follower.theta - memory.beta))),
                    abs(float(wrap(report.reference.theta - memory.beta))))
        follower = advance(robot, follower, command, dt).posture
        leader = step.posture
    assert memory is not None
    assert worst <= SWITCH_WINDOW + 1e-9
    assert float(memory.frame_switches) >= 4


def test_a_non_finite_leader_message_becomes_a_stop_and_is_reported() -> None:
    spec = follower_spec(ControllerName.CASCADE, TRIANGLE_SLOT)
    good = leader_motion(Posture.of(0.0, 0.0, 0.0, 0.0), 1.0, 0.0)
    follower = Posture.of(-1.4, 1.3, 0.0, 0.0)
    memory = start(spec, good, follower)
    bad = leader_motion(Posture.of(math.nan, 0.0, 0.0, 0.0), 1.0, 0.0)
    command, _, report = control(spec, memory, bad, follower, 0.01)
    assert bool(report.not_finite)
    assert bool(report.blown_up)
    assert float(command.nu) == 0.0
    assert float(command.omega) == 0.0


def test_a_huge_raw_command_is_reported_as_a_blow_up_and_saturated() -> None:
    # The paper's law at theta + phi = 90 deg divides by cos(psi) ~ 6e-17
    spec = follower_spec(ControllerName.PAPER, Slot(1.0, 0.3), gains=PaperGains())
    leader = leader_motion(Posture.of(0.0, 0.0, 0.2, 0.1), 1.0, 0.1)
    follower = Posture.of(-1.2, 0.1, 1.0, math.pi / 2 - 1.0)
    memory = start(spec, leader, follower)
    command, _, report = control(spec, memory, leader, follower, 0.01)
    assert bool(report.blown_up)
    limits = spec.robot.limits
    assert abs(float(command.nu)) <= limits.max_speed
    assert abs(float(command.omega)) <= limits.max_steer_rate
    assert bool(report.saturated)


def test_the_report_states_the_error_against_the_reference_it_tracked() -> None:
    spec = follower_spec(ControllerName.FRONT_POINT, TRIANGLE_SLOT)
    leader = leader_motion(Posture.of(3.0, 1.0, 0.4, 0.0), 2.0, 0.0)
    follower = Posture.of(1.0, 2.0, 0.0, 0.1)
    memory = start(spec, leader, follower)
    _, next_memory, report = control(spec, memory, leader, follower, 0.01)
    ref = report.reference
    assert math.isclose(float(report.position_error),
                        math.hypot(float(follower.x - ref.x), float(follower.y - ref.y)))
    assert math.isclose(float(report.heading_error), float(follower.theta - ref.theta),
                        abs_tol=1e-12)
    # the front-point law never rotates a frame
    assert float(next_memory.frame_switches) == 0.0


def test_follower_steps_a_batch_of_followers_at_once() -> None:
    spec = follower_spec(ControllerName.CASCADE, TRIANGLE_SLOT)
    leader = leader_motion(Posture.of(0.0, 0.0, 0.0, 0.0), 1.0, 0.0)
    followers = Posture.of(np.array([-1.4, -1.2, -2.0]), np.array([1.3, 1.5, 0.5]),
                           np.array([0.0, 0.2, -0.3]), np.array([0.0, 0.1, 0.0]))
    memory = start(spec, leader, followers)
    command, _, report = control(spec, memory, leader, followers, 0.01)
    assert command.nu.shape == (3,)
    for i in range(3):
        one = Posture.of(float(followers.x[i]), float(followers.y[i]), float(followers.theta[i]),
                         float(followers.phi[i]))
        single, _, _ = control(spec, start(spec, leader, one), leader, one, 0.01)
        assert math.isclose(float(single.nu), float(command.nu[i]), rel_tol=1e-12)
        assert math.isclose(float(single.omega), float(command.omega[i]), rel_tol=1e-12)
    assert report.position_error.shape == (3,)


def test_divergence_latches_a_stop_even_after_the_error_shrinks() -> None:
    spec = follower_spec(ControllerName.FRONT_POINT, TRIANGLE_SLOT)
    leader = leader_motion(Posture.of(0.0, 0.0, 0.0, 0.0), 1.0, 0.0)
    far = Posture.of(-20.0, 5.0, 0.0, 0.0)
    memory = start(spec, leader, far)
    command, memory, report = control(spec, memory, leader, far, 0.01, divergence_distance=10.0)
    assert float(report.position_error) > 10.0
    assert (float(command.nu), float(command.omega)) == (0.0, 0.0)
    # back on its slot: still stopped
    _, _, on_slot_report = control(spec, start(spec, leader, far), leader,
                                   report.reference, 0.01, divergence_distance=10.0)
    assert float(on_slot_report.position_error) < 1e-12
    command, memory, _ = control(spec, memory, leader, report.reference, 0.01,
                                 divergence_distance=10.0)
    assert (float(command.nu), float(command.omega)) == (0.0, 0.0)
    # while an undiverged follower at the same place is driven
    fresh, _, _ = control(spec, start(spec, leader, report.reference), leader,
                          report.reference, 0.01, divergence_distance=10.0)
    assert float(fresh.nu) > 0.5
