"""The compiled engine against the numpy reference: every sample of every series of the
:class:`SimResult` within the engines' promise (tests/support/engine_support.py: 1e-12, or a
bound from the case's own sensitivity to an ulp where the loop amplifies rounding), on every
shipped scenario (scalar and vectorised), on every controller and reference with both car
models, and with a conventional leader held every few steps; a formation it cannot run falls
back to numpy, saying so."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

from fwds_bringup.scenario.scenario import Scenario, default_controller, load_scenario
from fwds_bringup.scenario.shipped import resolve, shipped_names
from fwds_kinematics.batch import Formation, InitialState, SimResult, Timing, simulate
from fwds_kinematics.chains import FollowChange
from fwds_kinematics.compiled.driver import simulate_compiled
from fwds_kinematics.compiled.engine import Engine, run
from fwds_kinematics.controllers import (
    CLOSED_FORM_LAWS,
    CascadeGains,
    ControllerName,
    FrontPointGains,
)
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Profile, Straight, Turn
from fwds_kinematics.reference import ReferenceKind
from fwds_kinematics.reshape import SlotChange, SlotPlan, TransitionLimits
from fwds_kinematics.retune import ControllerChange
from fwds_kinematics.state import ModelKind, Posture
from tests.support.engine_support import FLOOR, beyond_promise, nudged_followers, sensitivities
from tests.support.kinematics_support import follower_spec, formation_behind

pytestmark = pytest.mark.engines

SCALAR_SECONDS = 4.0
"""Shipped scenarios are cut to this length for the fast set (the slow test runs them whole)."""
BATCH_SECONDS = 2.0
BATCH = 4


def series(result: SimResult) -> dict[str, np.ndarray]:
    """Every array of ``result`` by its dotted path."""
    found: dict[str, np.ndarray] = {}

    def walk(path: str, value: object) -> None:
        if isinstance(value, np.ndarray):
            found[path] = value
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            for f in dataclasses.fields(value):
                walk(f"{path}.{f.name}", getattr(value, f.name))
        elif isinstance(value, tuple):
            for i, item in enumerate(value):
                walk(f"{path}[{i}]", item)

    walk("result", result)
    return found


def differences(expected: SimResult, got: SimResult,
                nudged: SimResult | None = None) -> dict[str, tuple[float, float]]:
    """The series of ``got`` beyond the promise from ``expected``, with (gap, bound): the
    bound from the sensitivity ``nudged`` (the numpy run from postures an ulp away) shows,
    the floor without it."""
    want = series(expected)
    spread = {} if nudged is None else sensitivities(want, series(nudged))
    assert all(math.isfinite(s) for s in spread.values()), spread
    return beyond_promise(want, series(got), spread)


def engines_part(formation: Formation, initial: InitialState,
                 timing: Timing) -> dict[str, tuple[float, float]]:
    """Where the compiled run of a case breaks the promise from the numpy one."""
    expected = simulate(formation, initial, timing)
    nudged = simulate(formation, nudged_followers(initial), timing)
    return differences(expected, simulate_compiled(formation, initial, timing), nudged)


def spread(scenario: Scenario, count: int) -> InitialState:
    """The scenario's initial state with follower positions jittered (0.3 m, 1 sigma)."""
    rng = np.random.default_rng(7)
    return InitialState(scenario.initial.leader, tuple(
        Posture.of(p.x + rng.normal(0.0, 0.3, count), p.y + rng.normal(0.0, 0.3, count),
                   p.theta, p.phi)
        for p in scenario.initial.followers))


def shorter(name: str, seconds: float) -> Scenario:
    scenario = load_scenario(resolve(name))
    if scenario.timing.duration > seconds:
        scenario = scenario.with_duration(seconds)
    return scenario


def _compiled_shipped() -> list[str]:
    """The shipped scenarios the compiled engine runs (not those with the safety filter, which
    run on numpy: tested below)."""
    return [name for name in shipped_names()
            if load_scenario(resolve(name)).formation.safety_filter is None]


def _fast_first(names: list[str]) -> list[object]:
    """The default scenario in the fast set, the others slow (seconds together)."""
    return [pytest.param(name, marks=[] if name == "default" else [pytest.mark.slow])
            for name in names]


def test_the_series_comparison_sees_a_difference_of_one_part_in_a_billion() -> None:
    scenario = shorter("default", 1.0)
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    follower = result.followers[0]
    nudged = dataclasses.replace(follower, position_error=follower.position_error + 1e-9)
    changed = dataclasses.replace(result, followers=(nudged, *result.followers[1:]))
    assert differences(result, result) == {}
    assert set(differences(result, changed)) == {"result.followers[0].position_error"}


def test_the_bound_widens_for_a_loop_that_amplifies_rounding_and_not_for_a_stable_one() -> None:
    widest = {}
    for name in ("default", "paper_simulation"):  # backstepping; the printed law, unstable
        scenario = shorter(name, BATCH_SECONDS)
        initial = spread(scenario, BATCH)
        run = series(simulate(scenario.formation, initial, scenario.timing))
        nudged = series(simulate(scenario.formation, nudged_followers(initial),
                                 scenario.timing))
        widest[name] = max(sensitivities(run, nudged).values())
    assert widest["default"] < FLOOR < 1e3 * FLOOR < widest["paper_simulation"]


@pytest.mark.parametrize("name", _compiled_shipped())
def test_one_shipped_scenario_runs_compiled_as_on_numpy(name: str) -> None:
    scenario = shorter(name, SCALAR_SECONDS)
    assert engines_part(scenario.formation, scenario.initial, scenario.timing) == {}


@pytest.mark.parametrize("name", _fast_first(_compiled_shipped()))
def test_a_batch_of_a_shipped_scenario_runs_compiled_as_on_numpy(name: str) -> None:
    scenario = shorter(name, BATCH_SECONDS)
    initial = spread(scenario, BATCH)
    expected = simulate(scenario.formation, initial, scenario.timing)
    nudged = simulate(scenario.formation, nudged_followers(initial), scenario.timing)
    got = simulate_compiled(scenario.formation, initial, scenario.timing)
    assert got.followers[0].car.posture.x.shape == (scenario.timing.steps + 1, BATCH)
    assert differences(expected, got, nudged) == {}


@pytest.mark.slow
@pytest.mark.parametrize("name", _compiled_shipped())
def test_a_whole_shipped_scenario_runs_compiled_as_on_numpy(name: str) -> None:
    scenario = load_scenario(resolve(name))
    assert engines_part(scenario.formation, scenario.initial, scenario.timing) == {}


LAW_CASES = [
    # Each law on its own default reference in the fast set, the other reference slow.
    pytest.param(name, reference, id=f"{name.value}-{reference.value}",
                 marks=[] if reference is default_controller(name).reference
                 else [pytest.mark.slow])
    for name in CLOSED_FORM_LAWS for reference in ReferenceKind]


@pytest.mark.parametrize(("law", "reference"), LAW_CASES)
def test_every_law_on_either_reference_runs_compiled_as_on_numpy_for_both_car_models(
    law: ControllerName, reference: ReferenceKind
) -> None:
    # jamming_comparison: a conventional follower (that jams) and an FWDS one.
    base = shorter("jamming_comparison", 2.0)
    spec = dataclasses.replace(default_controller(law), reference=reference)
    scenario = base.with_controller(ControllerSpec(spec.name, spec.gains, spec.reference))
    kinds = {f.robot.model for f in scenario.formation.followers}
    assert kinds == {ModelKind.CONVENTIONAL, ModelKind.FWDS}
    for initial in (scenario.initial, spread(scenario, 3)):
        assert engines_part(scenario.formation, initial, scenario.timing) == {}


def test_a_conventional_leader_on_every_segment_held_every_three_steps_runs_as_on_numpy(
) -> None:
    # 12 m/s is beyond the leader's 10 m/s: its limits act too.
    profile = Profile((ConstantInputs(12.0, 0.2, 1.0), Straight(2.0, 1.0),
                       Circle(2.0, 3.0, Turn.RIGHT, 1.5), FigureEight(2.0, 6.0)))
    followers = (
        follower_spec(ControllerName.CASCADE, Slot(1.5, 0.4), ModelKind.CONVENTIONAL),
        follower_spec(ControllerName.BACKSTEPPING, Slot(1.5, -0.4), label="follower2"),
        follower_spec(ControllerName.FRONT_POINT, Slot(np.array([2.0, 3.0]), 0.0),
                      ModelKind.CONVENTIONAL, label="follower3"),
    )
    formation = formation_behind(profile, followers, ModelKind.CONVENTIONAL)
    timing = Timing(dt=0.01, duration=6.0, control_every=3)
    initial = InitialState(Posture.of(0.0, 0.0, 0.0, 0.0), (
        Posture.of(-1.5, 0.5, 0.2, 0.0), Posture.of(-1.5, -0.5, -0.2, 0.1),
        Posture.of(np.array([-2.0, -3.5]), 0.0, 0.0, 0.0)))
    assert engines_part(formation, initial, timing) == {}
    assert simulate(formation, initial, timing).leader.saturated.any()


def test_a_batch_the_compiled_engine_cannot_run_falls_back_to_numpy_and_says_so() -> None:
    scenario = shorter("default", 0.5)
    grid = Posture.of(np.full((2, 3), -1.0), np.zeros((2, 3)), 0.0, 0.0)
    initial = InitialState(scenario.initial.leader, (grid, scenario.initial.followers[1]))
    said: list[str] = []
    got = run(Engine.NUMBA, scenario.formation, initial, scenario.timing, said.append)
    expected = simulate(scenario.formation, initial, scenario.timing)
    assert differences(expected, got) == {}
    assert len(said) == 1
    assert "numba" in said[0] and "numpy" in said[0] and "(2, 3)" in said[0]


def test_a_formation_with_the_safety_filter_runs_on_numpy_and_says_so() -> None:
    scenario = shorter("crossing", 1.0)
    said: list[str] = []
    got = run(Engine.NUMBA, scenario.formation, scenario.initial, scenario.timing, said.append)
    assert differences(simulate(scenario.formation, scenario.initial, scenario.timing),
                       got) == {}
    assert len(said) == 1 and "safety filter" in said[0]


def test_the_numpy_engine_is_the_reference_simulator() -> None:
    scenario = shorter("default", 0.5)
    said: list[str] = []
    got = run(Engine.NUMPY, scenario.formation, scenario.initial, scenario.timing, said.append)
    assert differences(simulate(scenario.formation, scenario.initial, scenario.timing),
                       got) == {}
    assert said == []


def test_choosing_an_engine_does_not_import_numba_until_the_compiled_one_runs() -> None:
    code = ("import sys\n"
            "from fwds_kinematics.compiled.engine import Engine, run\n"
            "print('numba' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=60)
    assert done.stdout.strip() == "False"


@pytest.mark.slow  # two fresh interpreters loading numba: seconds
def test_a_second_process_loads_the_compiled_kernels_from_the_disk_cache() -> None:
    code = ("from fwds_bringup.scenario.scenario import load_scenario\n"
            "from fwds_bringup.scenario.shipped import resolve\n"
            "from fwds_kinematics.compiled import loop\n"
            "from fwds_kinematics.compiled.driver import simulate_compiled\n"
            "s = load_scenario(resolve('default')).with_duration(0.1)\n"
            "simulate_compiled(s.formation, s.initial, s.timing)\n"
            "stats = loop.simulate_block.stats\n"
            "print(sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))\n")
    for _ in range(2):  # the first may compile (a cold cache); the second must not
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True, timeout=300)
    hits, misses = (int(v) for v in done.stdout.split())
    assert (hits, misses) == (1, 0)


@pytest.mark.parametrize("reference", list(ReferenceKind))
def test_a_formation_whose_slots_move_gains_change_and_law_switches_runs_alike_on_both_engines(
        reference: ReferenceKind) -> None:
    scenario = load_scenario(resolve("default"))
    law = default_controller(ControllerName.FRONT_POINT)
    followers = tuple(dataclasses.replace(f, controller=dataclasses.replace(
        law, reference=reference)) for f in scenario.formation.followers)
    limits = TransitionLimits(0.5, math.radians(30.0))
    plans = (SlotPlan((SlotChange(100, Slot(3.0, 0.0)), SlotChange(250, Slot(1.9, -0.6))),
                      limits),
             None)
    gains = FrontPointGains()  # the law's defaults, which the follower has
    assert followers[1].controller.gains == gains
    law = followers[1].controller
    retunes = ((), (ControllerChange(150, dataclasses.replace(
                        law, gains=dataclasses.replace(gains, k_x=2.5, k_y=6.0))),
                    ControllerChange(300, dataclasses.replace(
                        law, gains=dataclasses.replace(gains, k_psi=2.0))),
                    ControllerChange(350, ControllerSpec(
                        ControllerName.CASCADE, CascadeGains(), law.reference))))
    formation = dataclasses.replace(scenario.formation, followers=followers, plans=plans,
                                    retunes=retunes)
    assert engines_part(formation, scenario.initial, Timing(0.01, SCALAR_SECONDS)) == {}
    # The changes did something: without them follower2 drives otherwise.
    still = simulate(dataclasses.replace(formation, retunes=()), scenario.initial,
                     Timing(0.01, SCALAR_SECONDS))
    moved = simulate(formation, scenario.initial, Timing(0.01, SCALAR_SECONDS))
    assert not np.array_equal(still.followers[1].car.posture.x, moved.followers[1].car.posture.x)
    assert np.array_equal(still.followers[1].car.posture.x[:151],
                          moved.followers[1].car.posture.x[:151])


def test_a_chain_whose_links_change_runs_alike_on_both_engines() -> None:
    scenario = load_scenario(resolve("default"))
    first, second = scenario.formation.followers
    followers = (first, dataclasses.replace(second, follows=first.name,
                                            slot=Slot(1.5, math.radians(-30.0))))
    formation = dataclasses.replace(scenario.formation, followers=followers,
                                    refollows=((), (FollowChange(200, "leader"),)))
    assert engines_part(formation, scenario.initial, Timing(0.01, SCALAR_SECONDS)) == {}
