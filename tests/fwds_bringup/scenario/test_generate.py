"""Generated formations (pure): every shape and profile gives a valid scenario whose slots and
starting postures keep the robots' footprints apart, the same for the same seed."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from fwds_bringup.cli import EXIT_BAD_INPUT, main
from fwds_bringup.scenario.generate import WHEELBASE, Profile, new_scenario
from fwds_bringup.scenario.scenario import parse_scenario
from fwds_bringup.verbs.scenario import PROFILES, SHAPES
from fwds_kinematics.compiled.engine import Engine, run
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.formation import target_point
from fwds_kinematics.shapes import Shape, shape_points
from fwds_kinematics.state import Posture


def _closest(points: list[tuple[float, float]]) -> float:
    return min(math.dist(a, b) for a, b in itertools.combinations(points, 2))


@pytest.mark.parametrize(("shape", "profile"), list(itertools.product(Shape, Profile)))
def test_every_shape_and_profile_is_a_valid_scenario_whose_slots_are_where_eq_11_puts_them(
        shape: Shape, profile: Profile) -> None:
    scenario = parse_scenario(new_scenario(20, shape, 2.0, profile, seed=3), "generated")
    followers = scenario.formation.followers
    assert len(followers) == 20
    leader = Posture.of(0.0, 0.0, 0.0, 0.0)
    targets = [tuple(float(v) for v in target_point(leader, f.slot)) for f in followers]
    np.testing.assert_allclose(targets, shape_points(shape, 20, 2.0), atol=1e-5)
    # At the start, no two footprints (discs of one wheelbase) overlap, the leader's neither.
    starts = [(0.0, 0.0)] + [(float(p.x), float(p.y)) for p in scenario.initial.followers]
    assert _closest(starts) > 2.0 * WHEELBASE


def test_the_same_seed_gives_the_same_scenario_and_another_seed_another_start() -> None:
    assert new_scenario(10, Shape.GRID, 2.0, seed=1) == new_scenario(10, Shape.GRID, 2.0, seed=1)
    one, two = (yaml.safe_load(new_scenario(10, Shape.GRID, 2.0, seed=s)) for s in (1, 2))
    assert one["shape"] == two["shape"] == {"kind": "grid", "spacing": 2.0}
    assert one["robots"]["follower1"]["initial"] != two["robots"]["follower1"]["initial"]


@pytest.mark.parametrize(("followers", "spacing", "field"), [
    (0, 2.0, "--followers"), (201, 2.0, "--followers"), (5, 1.0, "--spacing"),
    (5, math.nan, "--spacing")])
def test_a_count_or_spacing_out_of_range_is_refused_naming_it(
        followers: int, spacing: float, field: str) -> None:
    with pytest.raises(ConfigError) as refused:
        new_scenario(followers, Shape.LINE, spacing)
    assert refused.value.field == field


def test_the_verb_writes_a_scenario_and_refuses_to_overwrite_one(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ring.yaml"
    args = ["scenario", "new", "--followers", "8", "--shape", "ring", "--spacing", "2.5",
            "--profile", "eight", "--out", str(out)]
    assert main(args) == 0
    assert len(parse_scenario(out.read_text(), str(out)).formation.followers) == 8
    assert main(args) == EXIT_BAD_INPUT
    assert "--overwrite" in capsys.readouterr().err
    assert main([*args[:-2], "--spacing", "0.5", "--out", str(tmp_path / "x.yaml")]) == (
        EXIT_BAD_INPUT)


def test_the_verbs_choices_are_the_enums_values() -> None:
    assert tuple(s.value for s in Shape) == SHAPES
    assert tuple(p.value for p in Profile) == PROFILES


@pytest.mark.parametrize("shape", list(Shape))
def test_twelve_followers_of_every_shape_converge(shape: Shape) -> None:
    scenario = parse_scenario(new_scenario(12, shape, 2.0, seed=5), "generated")
    result = run(Engine.NUMBA, scenario.formation, scenario.initial, scenario.timing)
    for follower in result.followers:
        assert not follower.diverged.any(), follower.car.name
        assert follower.position_error[-1] < scenario.convergence_threshold, follower.car.name
