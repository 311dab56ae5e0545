"""A scenario's obstacles and safety settings (scenario/safety.py): read, defaulted from the
robots, and refused naming the field when wrong."""

from __future__ import annotations

import pytest
import yaml

from fwds_bringup.scenario.scenario import parse_scenario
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
