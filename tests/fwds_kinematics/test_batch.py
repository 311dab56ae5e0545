"""The in-process batch simulator (batch.py): determinism, the vectorised path, and that its
traces are what the car and controller functions produce."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import fields

import numpy as np
import pytest

from fwds_kinematics.batch import (
    Formation,
    InitialState,
    RobotTrace,
    SimResult,
    Timing,
    simulate,
)
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.formation import Slot, target_point
from fwds_kinematics.integrate import advance
from fwds_kinematics.leader import Circle, ConstantInputs, Profile, Straight, leader_input
from fwds_kinematics.reshape import SlotChange, SlotPlan, TransitionLimits, plan_table
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from tests.support.kinematics_support import WHEELBASE, follower_spec, formation_behind

FWDS = RobotParams(ModelKind.FWDS, WHEELBASE)


def formation(names: tuple[ControllerName, ...], slots: tuple[Slot, ...],
              kind: ModelKind = ModelKind.FWDS, profile: Profile | None = None) -> Formation:
    followers = tuple(
        follower_spec(name, slot, kind, label=f"follower{i + 1}")
        for i, (name, slot) in enumerate(zip(names, slots, strict=True))
    )
    return formation_behind(Profile((Circle(5.0, 10.0),)) if profile is None else profile,
                            followers)


TRIANGLE = (Slot(1.9, math.radians(-45.0)), Slot(1.9, math.radians(45.0)))
START = InitialState(Posture.of(0.0, 0.0, 0.0, 0.0),
                     (Posture.of(-1.5, 0.8, 0.1, 0.0), Posture.of(-1.2, -1.6, -0.2, 0.1)))


def all_arrays(result: SimResult) -> list[np.ndarray]:
    """Every recorded series of a result, in a fixed order."""

    def car(trace: RobotTrace) -> list[np.ndarray]:
        return [*trace.posture.as_array(), trace.command.nu, trace.command.omega,
                trace.saturated, trace.jammed]

    out = [result.time, *car(result.leader)]
    for f in result.followers:
        out += [*car(f.car), *f.reference.as_array(), f.position_error, f.heading_error,
                f.frame_switches, f.guarded, f.blown_up, f.infeasible, f.diverged]
    return out


@pytest.mark.parametrize("names", [(ControllerName.CASCADE, ControllerName.FRONT_POINT),
                                   (ControllerName.BACKSTEPPING, ControllerName.PAPER)])
def test_two_runs_are_identical_bit_for_bit(names: tuple[ControllerName, ...]) -> None:
    timing = Timing(0.01, 5.0)
    first = all_arrays(simulate(formation(names, TRIANGLE), START, timing))
    second = all_arrays(simulate(formation(names, TRIANGLE), START, timing))
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        assert a.dtype == b.dtype
        assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize(
    "name", [ControllerName.CASCADE, ControllerName.FRONT_POINT, ControllerName.BACKSTEPPING])
def test_a_batch_of_initial_conditions_equals_separate_scalar_runs(name: ControllerName) -> None:
    # (not the paper's law: it amplifies the last-bit differences between numpy's array and
    # scalar transcendental functions past 1e-12 as it blows up)
    rng = np.random.default_rng(7)
    b = 4
    leader = Posture.of(rng.uniform(-1, 1, b), rng.uniform(-1, 1, b), rng.uniform(-0.5, 0.5, b),
                        np.zeros(b))
    follower = Posture.of(leader.x - 1.5 + rng.uniform(-0.5, 0.5, b),
                          leader.y + 0.8 + rng.uniform(-0.5, 0.5, b),
                          leader.theta + rng.uniform(-0.3, 0.3, b), rng.uniform(-0.2, 0.2, b))
    distances, bearings = rng.uniform(1.0, 2.5, b), rng.uniform(-1.0, 1.0, b)
    slot = Slot(distances, bearings)
    timing = Timing(0.01, 3.0)
    batch = simulate(formation((name,), (slot,)), InitialState(leader, (follower,)), timing)
    arrays = all_arrays(batch)
    assert batch.followers[0].car.posture.x.shape == (timing.steps + 1, b)
    for i in range(b):
        one = simulate(
            formation((name,), (Slot(float(distances[i]), float(bearings[i])),)),
            InitialState(Posture.from_array(leader.as_array()[:, i]),
                         (Posture.from_array(follower.as_array()[:, i]),)),
            timing,
        )
        for got, want in zip(arrays[1:], all_arrays(one)[1:], strict=True):
            column = got[:, i]
            assert column.shape == want.shape
            if want.dtype == np.bool_:
                np.testing.assert_array_equal(column, want)
            else:
                np.testing.assert_allclose(column, want, rtol=0.0, atol=1e-12)


def test_the_trace_is_what_advance_does_to_each_recorded_command() -> None:
    result = simulate(formation((ControllerName.CASCADE,), TRIANGLE[:1]),
                      InitialState(START.leader, START.followers[:1]), Timing(0.01, 2.0))
    for trace, robot in ((result.leader, FWDS), (result.followers[0].car, FWDS)):
        p = trace.posture
        for k in range(0, len(result.time) - 1, 17):
            step = advance(robot, Posture(p.x[k], p.y[k], p.theta[k], p.phi[k]),
                           DriveInput(trace.command.nu[k], trace.command.omega[k]), 0.01)
            np.testing.assert_array_equal(step.posture.as_array(),
                                          [p.x[k + 1], p.y[k + 1], p.theta[k + 1], p.phi[k + 1]])


def test_the_leader_drives_its_profile_whatever_the_followers_do() -> None:
    profile = Profile((Circle(5.0, 10.0),))
    result = simulate(formation((ControllerName.PAPER,), TRIANGLE[:1], profile=profile),
                      InitialState(START.leader, START.followers[:1]), Timing(0.01, 2.0))
    posture = START.leader
    for k in range(len(result.time)):
        assert float(result.leader.posture.x[k]) == float(posture.x)
        assert float(result.leader.posture.y[k]) == float(posture.y)
        posture = advance(FWDS, posture, leader_input(profile, FWDS, posture, k * 0.01, 0.01),
                          0.01).posture


def test_commands_are_held_between_control_steps() -> None:
    every = 5
    result = simulate(formation((ControllerName.FRONT_POINT,), TRIANGLE[:1]),
                      InitialState(START.leader, START.followers[:1]),
                      Timing(0.01, 2.0, control_every=every))
    command = result.followers[0].car.command
    for series in (command.nu, command.omega):
        blocks = series[: (len(series) // every) * every].reshape(-1, every)
        assert np.all(blocks == blocks[:, :1])
        assert len(np.unique(blocks[:, 0])) > 10
    # and it still converges
    assert float(result.followers[0].position_error[-1]) < 0.1


def test_a_diverged_follower_is_stopped_and_stays_stopped() -> None:
    paper = (ControllerName.PAPER,)
    profile = Profile((ConstantInputs(5.0, 0.01),))
    initial = InitialState(Posture.of(2.0, 1.0, math.radians(30.0), -0.01),
                           (Posture.of(1.5, 1.5, math.radians(-15.0), math.radians(45.0)),))
    result = simulate(formation(paper, (Slot(1.9, math.radians(-45.0)),), profile=profile),
                      initial, Timing(0.01, 6.0, divergence_distance=3.0))
    trace = result.followers[0]
    assert np.any(trace.diverged)
    first = int(np.argmax(trace.diverged))
    assert float(trace.position_error[first]) > 3.0
    assert np.all(trace.diverged[first:])
    assert np.all(trace.car.command.nu[first:] == 0.0)
    assert np.all(trace.car.command.omega[first:] == 0.0)
    frozen = trace.car.posture.as_array()[:, first + 1:]
    assert np.all(frozen == frozen[:, :1])


def test_time_samples_and_shapes() -> None:
    timing = Timing(0.02, 1.0)
    result = simulate(formation((ControllerName.CASCADE,), TRIANGLE[:1]),
                      InitialState(START.leader, START.followers[:1]), timing)
    assert timing.steps == 50
    assert result.time.shape == (51,)
    np.testing.assert_allclose(result.time, np.arange(51) * 0.02)
    for f in fields(Posture):
        assert getattr(result.leader.posture, f.name).shape == (51,)
    assert result.followers[0].car.name == "follower1"
    assert result.leader.name == "leader"


@pytest.mark.parametrize("name", [ControllerName.FRONT_POINT, ControllerName.CASCADE])
def test_followers_of_a_jammed_leader_come_to_rest_near_their_slot(name: ControllerName) -> None:
    # A conventional leader steering hard under drive jams (about 3.5 s here) and stands still;
    # its followers must be told it stands still, not that it drives at nu / cos(phi).
    spec = follower_spec(name, Slot(1.5, 0.0))
    profile = Profile((Straight(1.0, 2.0), ConstantInputs(0.5, 1.0)))
    result = simulate(formation_behind(profile, (spec,), ModelKind.CONVENTIONAL),
                      InitialState(Posture.of(0.0, 0.0, 0.0, 0.0),
                                   (Posture.of(-1.5, 0.0, 0.0, 0.0),)),
                      Timing(0.01, 8.0))
    jammed = result.leader.jammed
    assert np.any(jammed)
    first = int(np.argmax(jammed))
    assert np.all(jammed[first:])
    settled = result.time >= result.time[first] + 3.0
    trace = result.followers[0]
    assert float(np.max(np.abs(trace.car.command.nu[settled]))) < 0.01
    assert float(np.max(trace.position_error[settled])) < 0.05


def test_the_leader_trace_reports_when_its_profile_asks_beyond_the_limits() -> None:
    # The profile asks for 20 m/s from a car limited to 10 m/s: the trace must say the
    # command was cut (the driver saturates before the car does, so the car sees no cut).
    result = simulate(formation((ControllerName.FRONT_POINT,), TRIANGLE[:1],
                                profile=Profile((ConstantInputs(20.0, 0.0),))),
                      InitialState(START.leader, START.followers[:1]), Timing(0.01, 0.5))
    assert np.all(result.leader.command.nu == FWDS.limits.max_speed)
    assert np.all(result.leader.saturated)


def test_a_moving_slot_carries_the_reference_along_its_plan_to_the_new_slot() -> None:
    limits = TransitionLimits(0.5, math.radians(30.0))
    plan = SlotPlan((SlotChange(500, Slot(3.0, 0.0)),), limits)
    moving = dataclasses.replace(
        formation((ControllerName.FRONT_POINT, ControllerName.FRONT_POINT), TRIANGLE),
        plans=(plan, None))
    timing = Timing(0.01, 20.0)
    result = simulate(moving, START, timing)
    table = plan_table(TRIANGLE[0], plan, timing.steps, timing.dt)
    # The reference point is eq. (11)'s on the plan's slot at every step.
    x_d, y_d = target_point(result.leader.posture, Slot(table[:, 0], table[:, 1]))
    follower = result.followers[0]
    np.testing.assert_allclose(follower.reference.x, x_d, atol=1e-12)
    np.testing.assert_allclose(follower.reference.y, y_d, atol=1e-12)
    # It holds until step 500, then moves within its limits, and the follower gets there.
    assert np.all(table[:501, :2] == (TRIANGLE[0].distance, TRIANGLE[0].bearing))
    assert np.all(np.abs(np.diff(table[:, 0])) <= limits.distance_rate * timing.dt * (1 + 1e-12))
    assert np.all(np.abs(np.diff(table[:, 1])) <= limits.bearing_rate * timing.dt * (1 + 1e-12))
    assert np.allclose(table[-1], (3.0, 0.0, 0.0, 0.0))
    assert follower.position_error[-1] < 0.01
    # The follower that holds its slot runs as it would without the plan.
    still = simulate(dataclasses.replace(moving, plans=()), START, timing)
    np.testing.assert_array_equal(result.followers[1].car.posture.x,
                                  still.followers[1].car.posture.x)


def test_a_plan_with_a_batch_of_scenarios_is_refused() -> None:
    moving = dataclasses.replace(
        formation((ControllerName.FRONT_POINT,), (Slot(np.array([1.9, 2.0]), 0.0),)),
        plans=(SlotPlan((), TransitionLimits(1.0, 1.0)),))
    with pytest.raises(ValueError, match="runs one scenario, not a batch"):
        simulate(moving, InitialState(START.leader, START.followers[:1]), Timing(0.01, 0.1))
