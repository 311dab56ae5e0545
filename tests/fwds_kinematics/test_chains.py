"""Chains (chains.py): whom a follower follows, checked and ordered; a chained follower's
target is eq. (11) behind the robot it follows, at every sample; points and slots convert
both ways; a follows change takes effect at its step."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from fwds_kinematics.batch import Formation, InitialState, Timing, simulate
from fwds_kinematics.chains import (
    LEADER,
    ChainError,
    FollowChange,
    answer_order,
    broadcast_motion,
    chain_points,
    chain_slots,
    check_followable,
    order_table,
    source_table,
    sources_of,
)
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.formation import Slot, target_point
from fwds_kinematics.leader import Circle, Profile, Turn, drive
from fwds_kinematics.shapes import Shape, shape_points
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from tests.support.kinematics_support import WHEELBASE, follower_spec, formation_behind

NAMES = ("f1", "f2", "f3")


def test_each_follower_gets_the_index_of_the_robot_it_follows() -> None:
    assert sources_of("lead", NAMES, ("lead", "f1", "f2")) == (LEADER, 0, 1)
    assert sources_of("lead", NAMES, ("f3", "lead", "lead")) == (2, LEADER, LEADER)


@pytest.mark.parametrize(("follows", "said"), [
    (("lead", "f2", "f2"), "f2 follows itself"),
    (("lead", "ghost", "f1"), "'ghost', which is neither the leader"),
    (("f2", "f3", "f1"), "a cycle in follows: f1 -> f2 -> f3 -> f1"),
    (("lead", "f3", "f2"), "a cycle in follows: f2 -> f3 -> f2"),
])
def test_a_follows_relation_that_misses_the_leader_is_refused_naming_why(
        follows: tuple[str, ...], said: str) -> None:
    with pytest.raises(ChainError, match=said.replace("(", r"\(")):
        sources_of("lead", NAMES, follows)


def test_followers_answer_after_the_robot_they_follow_by_depth_then_index() -> None:
    assert answer_order((1, 2, LEADER)) == (2, 1, 0)
    assert answer_order((LEADER, 0, LEADER, 0)) == (0, 2, 1, 3)


def test_the_source_table_holds_each_change_from_its_step() -> None:
    table = source_table((LEADER, LEADER), [[], [(3, 0), (5, LEADER)]], 6)
    assert table[:, 1].tolist() == [LEADER] * 3 + [0, 0] + [LEADER] * 2
    assert table[:, 0].tolist() == [LEADER] * 7
    assert order_table(table)[3].tolist() == [0, 1]


@pytest.mark.parametrize("shape", list(Shape))
def test_points_of_a_chain_and_their_slots_convert_both_ways(shape: Shape) -> None:
    points = shape_points(shape, 5, 2.0)
    sources = (LEADER, 0, 1, LEADER, 3)
    slots = chain_slots(points, sources)
    np.testing.assert_allclose(chain_points(slots, sources), points, atol=1e-12)
    # Behind the leader, a slot is the shape's own.
    assert math.isclose(float(slots[0].distance), math.hypot(*points[0]))


def test_a_followed_robot_broadcasts_what_the_leader_driver_would_for_the_same_command() -> None:
    robot = RobotParams(ModelKind.CONVENTIONAL, WHEELBASE)
    posture = Posture.of(1.0, 2.0, 0.3, 0.4)
    step = drive(Profile((Circle(1.0, 5.0, Turn.LEFT),)), robot, posture, 0.0, 0.01)
    told = broadcast_motion(robot, posture, step.command)
    assert (float(told.speed), float(told.omega)) == (float(step.motion.speed),
                                                      float(step.motion.omega))
    jammed = broadcast_motion(robot, Posture.of(0.0, 0.0, 0.0, 1.55), DriveInput.of(1.0, 0.0))
    assert float(jammed.speed) == 0.0


def _column(follows: tuple[str | None, ...], changes: tuple[tuple[FollowChange, ...], ...] = ()
            ) -> tuple[Formation, InitialState]:
    """Three followers on slot (1.5 m, 0) behind the robots ``follows`` names, the leader
    circling."""
    followers = tuple(
        dataclasses.replace(follower_spec(ControllerName.FRONT_POINT, Slot(1.5, 0.0),
                                          label=name), follows=followed)
        for name, followed in zip(NAMES, follows, strict=True))
    formation = formation_behind(Profile((Circle(0.8, 6.0, Turn.LEFT),)), followers)
    formation = dataclasses.replace(formation, refollows=changes)
    initial = InitialState(Posture.of(0.0, 0.0, 0.0, 0.0), tuple(
        Posture.of(-1.6 * (i + 1), 0.3, 0.0, 0.0) for i in range(3)))
    return formation, initial


def test_a_chained_follower_targets_eq11_behind_the_follower_it_follows_at_every_sample() -> None:
    formation, initial = _column((None, "f1", "f2"))
    result = simulate(formation, initial, Timing(0.01, 8.0))
    for i, source in ((1, 0), (2, 1)):
        ahead = result.followers[source].car.posture
        x_d, y_d = target_point(ahead, Slot(1.5, 0.0))
        reference = result.followers[i].reference
        assert np.max(np.hypot(reference.x - x_d, reference.y - y_d)) < 1e-12
    # and the column holds: every link of it converges
    for trace in result.followers:
        assert float(trace.position_error[-1]) < 0.05


def test_a_follows_change_takes_effect_at_its_step_and_not_before() -> None:
    changes = ((), (), (FollowChange(300, "f1"),))
    formation, initial = _column((None, "f1", "f2"), changes)
    moved = simulate(formation, initial, Timing(0.01, 5.0))
    still = simulate(dataclasses.replace(formation, refollows=()), initial, Timing(0.01, 5.0))
    third, before = moved.followers[2], still.followers[2]
    assert np.array_equal(third.car.posture.x[:301], before.car.posture.x[:301])
    x_d, y_d = target_point(moved.followers[0].car.posture, Slot(1.5, 0.0))
    after = slice(300, None)
    assert np.max(np.hypot(third.reference.x[after] - x_d[after],
                           third.reference.y[after] - y_d[after])) < 1e-12


def test_a_follows_change_into_a_cycle_is_refused() -> None:
    formation = _column((None, "f1", "f2"))[0]
    cyclic = dataclasses.replace(formation, refollows=((FollowChange(10, "f3"),), (), ()))
    with pytest.raises(ChainError, match="cycle"):
        cyclic.source_table(20)


def test_robots_that_may_follow_one_another_during_a_run_are_refused() -> None:
    check_followable({"f1": {"lead"}, "f2": {"f1", "lead"}, "f3": {"f2", "f1"}})
    with pytest.raises(ChainError, match="f1 -> f3 -> f1"):
        check_followable({"f1": {"lead", "f3"}, "f2": {"lead"}, "f3": {"f1"}})
