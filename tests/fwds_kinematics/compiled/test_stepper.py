"""The nodes' step functions on the compiled kernels against numpy's: a car's advance and
saturation, a follower's start and control step (command, memory, report) and its prediction
of the leader, equal to 1e-12 on
random postures with every law on either reference and car model; over many steps of one
closed loop within the engines' promise (tests/support/engine_support.py); with non-finite
commands and a latched divergence; what the kernels do not cover steps on numpy, saying so."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from fwds_kinematics import follower, integrate, prediction
from fwds_kinematics.compiled.engine import NUMPY_STEPPER, Engine, Stepper, stepper
from fwds_kinematics.controllers import CLOSED_FORM_LAWS, ControllerName, FrontPointGains
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.reference import ReferenceKind, TrailerState
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from tests.support.engine_support import FLOOR, beyond_promise, by_series, nudged, sensitivities
from tests.support.kinematics_support import WHEELBASE, follower_spec

pytestmark = pytest.mark.engines

DT = 0.01
CASES = list(itertools.product(CLOSED_FORM_LAWS, ReferenceKind, ModelKind))


def leaves(value: object, path: str = "") -> dict[str, float]:
    """Every number of a (nested) dataclass or tuple result, by its path."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: v for f in dataclasses.fields(value)
                for k, v in leaves(getattr(value, f.name), f"{path}.{f.name}").items()}
    if isinstance(value, tuple):
        return {k: v for i, item in enumerate(value)
                for k, v in leaves(item, f"{path}[{i}]").items()}
    return {path: float(np.asarray(value, dtype=np.float64))}


def assert_same(expected: object, got: object) -> None:
    want, have = leaves(expected), leaves(got)
    assert want.keys() == have.keys()
    gaps = {k: abs(want[k] - have[k]) for k in want
            if not (math.isnan(want[k]) and math.isnan(have[k]))}
    assert all(g <= FLOOR for g in gaps.values()), {k: g for k, g in gaps.items()
                                                   if not g <= FLOOR}


@pytest.fixture(scope="module")
def compiled() -> Stepper:
    steps = stepper(Engine.NUMBA, RobotParams(ModelKind.FWDS, WHEELBASE))
    assert steps.engine is Engine.NUMBA
    return steps


def random_posture(rng: np.random.Generator, steer: float = 1.2) -> Posture:
    return Posture.of(rng.normal(0.0, 2.0), rng.normal(0.0, 2.0), rng.uniform(-math.pi, math.pi),
                      rng.uniform(-steer, steer))


def random_motion(rng: np.random.Generator, kind: ModelKind) -> LeaderMotion:
    # Steering up to 1.5 rad: a fifth of the feasible references are infeasible.
    return LeaderMotion(random_posture(rng, 1.5), np.asarray(rng.uniform(-1.5, 1.5)),
                        np.asarray(rng.uniform(-1.0, 1.0)), 0.6, kind)


@pytest.mark.parametrize(("law", "reference", "kind"), CASES)
def test_a_control_step_equals_numpy_on_random_postures(
        compiled: Stepper, law: ControllerName, reference: ReferenceKind,
        kind: ModelKind) -> None:
    rng = np.random.default_rng(11)
    spec = follower_spec(law, Slot(1.9, rng.uniform(-1.0, 1.0)), kind, reference=reference)
    flagged = set()
    for _ in range(60):
        motion, posture = random_motion(rng, kind), random_posture(rng)
        memory = follower.start(spec, motion, posture)
        assert_same(memory, compiled.start(spec, motion, posture))
        # Any memory, not only a first one: a trailer and a frame off their steady state.
        memory = dataclasses.replace(
            memory, trailer=TrailerState(np.asarray(rng.uniform(-math.pi, math.pi)),
                                         memory.trailer.psi_d),
            beta=np.asarray(rng.uniform(-math.pi, math.pi)),
            frame_switches=np.asarray(float(rng.integers(0, 5))))
        expected = follower.control(spec, memory, motion, posture, 0.02, 5.0)
        assert_same(expected, compiled.control(spec, memory, motion, posture, 0.02, 5.0))
        feasibility = expected[2].feasibility
        flagged.add((bool(feasibility.inside_turning_radius),
                     bool(feasibility.steering_beyond_limit)))
    if reference is ReferenceKind.FEASIBLE:  # the draws reach either infeasibility alone
        assert {(True, False), (False, True)} <= flagged


@pytest.mark.parametrize(("law", "reference", "kind"), CASES)
def test_a_closed_loop_of_compiled_steps_follows_the_numpy_one(
        compiled: Stepper, law: ControllerName, reference: ReferenceKind,
        kind: ModelKind) -> None:
    """300 steps of a follower behind a turning leader, each engine on its own state: the
    memory carried (trailer, frame, switches) and the cars stay within the promise, the
    sensitivity measured by the numpy loop from a car an ulp away."""
    spec = follower_spec(law, Slot(1.9, -0.7), kind, reference=reference)
    robot = RobotParams(kind, 0.6)
    lead, pose = Posture.of(0.0, 0.0, 0.0, 0.3), Posture.of(-1.5, 1.0, 0.4, 0.0)
    runs = [(NUMPY_STEPPER, pose), (NUMPY_STEPPER, nudged(pose)), (compiled, pose)]
    traces = []
    for steps, car in runs:
        leader = lead
        motion = LeaderMotion(leader, np.asarray(1.0), np.asarray(0.05), 0.6, kind)
        memory = steps.start(spec, motion, car)
        trace = []
        for _ in range(300):
            motion = LeaderMotion(leader, np.asarray(1.0), np.asarray(0.05), 0.6, kind)
            command, memory, report = steps.control(spec, memory, motion, car, DT, 50.0)
            car = steps.advance(spec.robot, car, command, DT).posture
            leader = steps.advance(robot, leader, DriveInput.of(1.0, 0.05), DT).posture
            trace.append((command, memory, report, car))
        traces.append(by_series(leaves(tuple(trace))))
    expected, moved, got = traces
    assert beyond_promise(expected, got, sensitivities(expected, moved)) == {}


@pytest.mark.parametrize("kind", list(ModelKind))
def test_a_car_step_and_its_limits_equal_numpy_with_commands_past_every_limit(
        compiled: Stepper, kind: ModelKind) -> None:
    rng = np.random.default_rng(5)
    robot = RobotParams(kind, WHEELBASE)
    commands = [DriveInput.of(rng.uniform(-6.0, 6.0), rng.uniform(-6.0, 6.0))
                for _ in range(60)] + [DriveInput.of(math.nan, 1.0),
                                       DriveInput.of(1.0, math.inf)]
    for command in commands:
        posture = random_posture(rng, 1.55)  # past a conventional car's jam angle too
        assert_same(integrate.advance(robot, posture, command, DT),
                    compiled.advance(robot, posture, command, DT))
        assert_same(integrate.saturate(command, posture.phi, robot.limits, DT),
                    compiled.saturate(command, posture.phi, robot.limits, DT))


@pytest.mark.parametrize("kind", list(ModelKind))
def test_a_leader_predicted_ahead_equals_numpy_over_short_and_long_ages(
        compiled: Stepper, kind: ModelKind) -> None:
    rng = np.random.default_rng(11)
    # Under one step, a few, and many; none (age 0, and nan: no age known) returns it as is.
    for age in (0.0, math.nan, 0.004, DT, 0.037, 0.25, *rng.uniform(0.0, 0.6, 20)):
        motion = random_motion(rng, kind)
        want, got = prediction.predict(motion, age, DT), compiled.predict(motion, age, DT)
        assert_same((want.posture, want.speed, want.omega, want.wheelbase),
                    (got.posture, got.speed, got.omega, got.wheelbase))
        assert got.model is kind


def test_divergence_latches_as_in_numpy(compiled: Stepper) -> None:
    spec = follower_spec(ControllerName.FRONT_POINT, Slot(1.9, 0.0))
    far = Posture.of(30.0, 0.0, 0.0, 0.0)
    motion = random_motion(np.random.default_rng(3), ModelKind.FWDS)
    memory = follower.start(spec, motion, far)
    results = [steps.control(spec, memory, motion, far, DT, 10.0)
               for steps in (NUMPY_STEPPER, compiled)]
    assert bool(results[1][1].diverged) and float(results[1][0].nu) == 0.0
    near = Posture.of(0.0, 0.0, 0.0, 0.0)  # back in reach: still stopped for good
    assert_same(follower.control(spec, results[0][1], motion, near, DT, 10.0),
                compiled.control(spec, results[1][1], motion, near, DT, 10.0))


def test_the_numpy_engine_steps_on_the_reference_functions() -> None:
    assert stepper(Engine.NUMPY, RobotParams(ModelKind.FWDS, WHEELBASE)) is NUMPY_STEPPER
    assert NUMPY_STEPPER.control is follower.control
    assert NUMPY_STEPPER.advance is integrate.advance
    assert NUMPY_STEPPER.predict is prediction.predict


def test_a_controller_the_kernels_do_not_cover_steps_on_numpy_saying_why() -> None:
    # The printed law with another law's gains: no compiled row exists for it.
    odd = ControllerSpec(ControllerName.PAPER, FrontPointGains(), ReferenceKind.EQ11)
    spec = FollowerSpec("follower1", RobotParams(ModelKind.FWDS, WHEELBASE), Slot(1.0, 0.0), odd)
    told: list[str] = []
    assert stepper(Engine.NUMBA, spec.robot, spec.controller, told.append) is NUMPY_STEPPER
    assert len(told) == 1 and "FrontPointGains" in told[0] and "numpy" in told[0]
