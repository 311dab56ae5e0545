"""A scenario's obstacles and safety settings (scenario/safety.py): read, with obstacle maps
from files beside it inlined, defaulted from the robots, and refused naming the file and field
when wrong."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fwds_bringup.scenario.scenario import load_scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.obstacles import CircleObstacle, PolygonObstacle


def _scenario(**changes: object) -> str:
    document = yaml.safe_load(resolve("default").read_text(encoding="utf-8"))
    document.update(changes)
    return yaml.safe_dump(document)


def test_obstacles_and_safety_are_read_with_the_margin_from_the_robots() -> None:
    scenario = parse_scenario(_scenario(
        obstacles=[{"circle": {"x": 1.0, "y": 2.0, "radius": 0.5}},
                   {"polygon": [[0, 0], [1, 0], [1, 1], [0, 1]]}],
        safety={"enabled": True}), "s.yaml")
    formation = scenario.formation
    assert formation.obstacles == (CircleObstacle(1.0, 2.0, 0.5), PolygonObstacle(
        ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))))
    assert formation.safety_filter is not None
    assert formation.safety_filter.margin == pytest.approx(0.2 * 0.5)


def test_without_enabled_the_section_only_asks_for_the_separation_metrics() -> None:
    formation = parse_scenario(_scenario(safety={"margin": 0.3}), "s.yaml").formation
    assert formation.safety is not None and formation.safety_filter is None
    assert parse_scenario(_scenario(), "s.yaml").formation.safety is None


@pytest.mark.parametrize(("changes", "field", "allowed"), [
    ({"obstacles": [{"circle": {"x": 1.0, "y": 2.0, "radius": 0.0}}]},
     "obstacles[0].circle.radius", "> 0"),
    ({"obstacles": [{"polygon": [[0, 0], [0, 1], [1, 1]]}]}, "obstacles[0].polygon",
     "counter-clockwise"),
    ({"obstacles": [{"polygon": [[0, 0], [1, 0]]}]}, "obstacles[0].polygon", "3 or more"),
    ({"obstacles": [{"box": {}}]}, "obstacles[0].(kind)", "exactly one of circle, polygon"),
    ({"safety": {"enabled": "yes"}}, "safety.enabled", "true or false"),
    ({"safety": {"margin": -1.0}}, "safety.margin", "> 0"),
    ({"safety": {"radius": 1.0}}, "safety.radius", "known keys"),
])
def test_a_bad_obstacle_or_safety_setting_is_refused_naming_the_field(
        changes: dict[str, object], field: str, allowed: str) -> None:
    with pytest.raises(ConfigError) as caught:
        parse_scenario(_scenario(**changes), "s.yaml")
    assert caught.value.field == field and allowed in caught.value.allowed


WALLS = [{"polygon": [[14, 0.8], [22, 0.8], [22, 4], [14, 4]]},
         {"circle": {"x": 30.0, "y": 0.0, "radius": 1.0}}]


def _with_map(folder: Path, walls: object) -> Path:
    (folder / "maps").mkdir()
    (folder / "maps" / "walls.yaml").write_text(yaml.safe_dump(walls))
    path = folder / "s.yaml"
    path.write_text(_scenario(obstacles=[{"circle": {"x": 1.0, "y": 2.0, "radius": 0.5}},
                                         {"map": "maps/walls.yaml"}]))
    return path


def test_an_obstacle_map_beside_the_scenario_is_read_and_inlined_in_its_text(
        tmp_path: Path) -> None:
    scenario = load_scenario(_with_map(tmp_path, {"obstacles": WALLS}))
    expected = parse_scenario(_scenario(obstacles=[
        {"circle": {"x": 1.0, "y": 2.0, "radius": 0.5}}, *WALLS]), "s.yaml").formation.obstacles
    assert scenario.formation.obstacles == expected and len(expected) == 3
    # The text a bag records names no other file: read back anywhere, it is the same.
    assert "map" not in yaml.safe_load(scenario.text)["obstacles"][1]
    assert parse_scenario(scenario.text, "bag").formation.obstacles == expected


@pytest.mark.parametrize(("walls", "source", "field", "allowed"), [
    (None, "s.yaml", "obstacles[1].map", "readable YAML file"),
    ({"obstacles": [{"polygon": [[0, 0], [0, 1], [1, 1]]}]}, "maps/walls.yaml",
     "obstacles[0].polygon", "counter-clockwise"),
    ({"obstacles": [{"map": "other.yaml"}]}, "maps/walls.yaml", "obstacles[0].(kind)",
     "exactly one of circle, polygon"),
    ({"walls": WALLS}, "maps/walls.yaml", "walls", "known keys"),
], ids=["missing", "bad-polygon", "nested-map", "unknown-key"])
def test_a_bad_obstacle_map_is_refused_naming_its_file_and_field(
        tmp_path: Path, walls: object, source: str, field: str, allowed: str) -> None:
    path = _with_map(tmp_path, walls)
    if walls is None:
        (tmp_path / "maps" / "walls.yaml").unlink()
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    error = caught.value
    assert error.source == str(tmp_path / source)
    assert error.field == field and allowed in error.allowed, error
