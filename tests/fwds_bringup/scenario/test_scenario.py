"""Scenario files: every shipped one loads; bad ones fail naming file, field and what is allowed."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from fwds_bringup.scenario.scenario import load_scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve, shipped_names
from fwds_kinematics.controllers import BacksteppingGains, ControllerName
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.reference import ReferenceKind
from fwds_kinematics.shapes import Shape, shape_slots
from fwds_kinematics.state import ModelKind
from fwds_sim.wire.origin import ConflictPolicy

REQUIRED_SCENARIOS = {
    "default", "paper_simulation", "paper_experiment", "circle_10m_5ms", "circle_1m",
    "straight_line", "figure_eight", "jamming_comparison",
}

MINIMAL = {
    "robots": {
        "lead": {"initial": {"x": 0.0, "y": 0.0, "theta_deg": 0.0, "phi_deg": 0.0}},
        "f1": {
            "follows": "lead",
            "slot": {"distance": 1.0, "bearing_deg": -45.0},
            "initial": {"x": -1.0, "y": 0.5, "theta_deg": 0.0, "phi_deg": 0.0},
        },
    },
    "leader_profile": {"kind": "straight", "speed": 1.0},
    "controller": {"name": "cascade"},
    "timing": {"dt": 0.01, "duration": 1.0},
}


def _with(path: list[str], value: object) -> str:
    document = yaml.safe_load(yaml.safe_dump(MINIMAL))
    node = document
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return yaml.safe_dump(document)


def _error(text: str) -> ConfigError:
    with pytest.raises(ConfigError) as caught:
        parse_scenario(text, "bad.yaml")
    return caught.value


def test_every_required_scenario_is_shipped_and_loads() -> None:
    assert set(shipped_names()) >= REQUIRED_SCENARIOS
    for name in shipped_names():
        scenario = load_scenario(resolve(name))
        assert scenario.name == name
        assert scenario.formation.followers


def test_a_minimal_scenario_fills_in_defaults() -> None:
    scenario = parse_scenario(yaml.safe_dump(MINIMAL), "ok.yaml")
    (follower,) = scenario.formation.followers
    assert scenario.formation.leader.name == "lead"
    assert follower.controller.name is ControllerName.CASCADE
    assert follower.controller.reference is ReferenceKind.FEASIBLE
    assert follower.robot.model is ModelKind.FWDS
    assert follower.slot.bearing == pytest.approx(math.radians(-45.0))
    assert scenario.timing.steps == 100
    assert scenario.leader_conflict is ConflictPolicy.HOLD


def test_the_paper_simulation_has_the_bearing_fix_and_the_printed_controller() -> None:
    scenario = load_scenario(resolve("paper_simulation"))
    bearings = sorted(math.degrees(float(f.slot.bearing)) for f in scenario.formation.followers)
    assert bearings == pytest.approx([-45.0, 45.0])
    assert {f.controller.name for f in scenario.formation.followers} == {ControllerName.PAPER}


def test_the_jamming_comparison_pits_a_conventional_car_against_an_fwds_car() -> None:
    scenario = load_scenario(resolve("jamming_comparison"))
    models = {f.robot.model for f in scenario.formation.followers}
    assert models == {ModelKind.CONVENTIONAL, ModelKind.FWDS}


def test_an_unknown_key_is_named_with_the_keys_that_are_known() -> None:
    error = _error(_with(["timing", "dtt"], 0.01))
    assert error.source == "bad.yaml"
    assert error.field == "timing.dtt"
    assert "duration" in error.allowed


def test_a_wrong_type_names_the_field_and_the_type_expected() -> None:
    error = _error(_with(["robots", "f1", "slot", "distance"], "far"))
    assert error.field == "robots.f1.slot.distance"
    assert "number" in error.allowed
    assert error.found == "far"


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (["defaults"], {"wheelbase": 0.0}, "defaults.wheelbase"),
        (["robots", "f1", "wheelbase"], -0.5, "robots.f1.wheelbase"),
        (["controller", "gains"], {"k0": 0.0}, "controller.gains.k0"),
        (["controller", "name"], "pid", "controller.name"),
        (["timing", "dt"], 0.0, "timing.dt"),
        (["robots", "f1", "initial", "phi_deg"], 120.0, "robots.f1.initial.phi_deg"),
        (["robots", "f1", "model"], "tank", "robots.f1.model"),
        (["leader_profile"], {"kind": "spiral"}, "leader_profile[0].kind"),
        (["leader_conflict"], "obey", "leader_conflict"),
    ],
)
def test_an_impossible_value_is_rejected_with_its_field(
    path: list[str], value: object, field: str
) -> None:
    assert _error(_with(path, value)).field == field


def test_a_follower_without_a_leader_is_rejected() -> None:
    error = _error(_with(["robots", "f1", "follows"], "ghost"))
    assert error.field == "robots.f1.follows"
    assert "lead" in error.allowed


def test_two_leaders_are_rejected() -> None:
    text = _with(["robots", "f2"], {"initial": {"x": 0, "y": 0, "theta_deg": 0, "phi_deg": 0}})
    assert "exactly one" in _error(text).allowed


def test_a_duration_on_the_last_profile_segment_is_rejected() -> None:
    error = _error(_with(["leader_profile"], {"kind": "straight", "speed": 1.0, "duration": 2}))
    assert error.field == "leader_profile[0].duration"


def test_a_missing_file_is_a_config_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as caught:
        load_scenario(tmp_path / "nope.yaml")
    assert "nope.yaml" in str(caught.value)


def test_invalid_yaml_is_a_config_error() -> None:
    assert _error("robots: [unclosed").field == "(document)"


def test_an_unknown_scenario_name_lists_the_shipped_ones() -> None:
    with pytest.raises(ConfigError) as caught:
        resolve("no_such_scenario")
    assert "default" in caught.value.allowed


def test_a_controller_override_is_written_into_the_scenario_text_the_bag_keeps() -> None:
    document = yaml.safe_load(yaml.safe_dump(MINIMAL))
    document["robots"]["f1"]["controller"] = {"name": "paper"}
    scenario = parse_scenario(yaml.safe_dump(document), "test.yaml")
    spec = ControllerSpec(ControllerName.BACKSTEPPING, BacksteppingGains(k1=3.0, k2=0.5),
                          ReferenceKind.EQ11)
    overridden = scenario.with_controller(spec)
    reread = parse_scenario(overridden.text, "reread.yaml")
    assert reread.formation == overridden.formation
    assert [f.controller for f in reread.formation.followers] == [spec]


def test_a_shorter_run_is_written_into_the_scenario_text_the_bag_keeps() -> None:
    scenario = parse_scenario(yaml.safe_dump(MINIMAL), "test.yaml")
    shorter = scenario.with_duration(scenario.timing.duration / 2)
    reread = parse_scenario(shorter.text, "reread.yaml")
    assert shorter.timing.duration == scenario.timing.duration / 2
    assert reread.timing == shorter.timing
    assert (reread.formation, reread.initial) == (scenario.formation, scenario.initial)


def _shaped(shape: object, *, keep_slot: bool = False) -> str:
    document = yaml.safe_load(yaml.safe_dump(MINIMAL))
    document["robots"]["f2"] = {"follows": "lead",
                                "initial": {"x": -1.0, "y": -0.5, "theta_deg": 0.0,
                                            "phi_deg": 0.0}}
    if not keep_slot:
        del document["robots"]["f1"]["slot"]
    document["shape"] = shape
    return yaml.safe_dump(document)


def test_a_shape_gives_the_followers_its_slots_in_the_order_listed() -> None:
    scenario = parse_scenario(_shaped({"kind": "v", "spacing": 2.5}), "v.yaml")
    assert [f.slot for f in scenario.formation.followers] == shape_slots(Shape.V, 2, 2.5)
    # The spacing defaults to three wheelbases of the longest robot.
    default = parse_scenario(_shaped({"kind": "column"}), "column.yaml")
    assert [f.slot.distance for f in default.formation.followers] == pytest.approx([1.5, 3.0])


@pytest.mark.parametrize(("shape", "keep_slot", "field", "allowed"), [
    ({"kind": "wedge"}, False, "shape.kind", "one of line, column, v, triangle, diamond"),
    ({"kind": "ring", "spacing": 0}, False, "shape.spacing", "a finite number > 0"),
    ({"kind": "ring", "gap": 1}, False, "shape.gap", "one of the known keys"),
    ({"kind": "ring"}, True, "robots.f1.slot", "no slot: the scenario's `shape:`"),
])
def test_a_bad_shape_or_a_slot_beside_one_is_refused_naming_the_field(
        shape: object, keep_slot: bool, field: str, allowed: str) -> None:
    error = _error(_shaped(shape, keep_slot=keep_slot))
    assert error.field == field
    assert allowed in error.allowed


def test_without_a_shape_every_follower_needs_its_slot() -> None:
    document = yaml.safe_load(yaml.safe_dump(MINIMAL))
    del document["robots"]["f1"]["slot"]
    assert _error(yaml.safe_dump(document)).field == "robots.f1.slot"
