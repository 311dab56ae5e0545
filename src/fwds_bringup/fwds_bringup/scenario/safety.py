"""A scenario's ``obstacles:`` and ``safety:``, validated.

Layout (world frame, m)::

    obstacles:
      - {circle: {x: 10.0, y: 3.0, radius: 1.0}}
      - {polygon: [[12, -4], [14, -4], [14, -1.5], [12, -1.5]]}   # convex, counter-clockwise
      - {map: walls.yaml}       # a file of more, under its own obstacles: (relative to this one)
    safety: {enabled: true, margin: 0.1, gamma: 2.0, lookahead: 0.1, hold_time: 2.0}

A map is read when the scenario is (:func:`inline_maps`) and its obstacles take its place in
the scenario's text, so what a bag records as run names no other file.

The filter runs with ``enabled: true`` (without, the section still asks for the separation
metrics, to study the scenario unfiltered); its ``margin`` defaults to
:data:`MARGIN_IN_WHEELBASES` of the longest robot, ``lookahead`` to
:data:`LOOKAHEAD_IN_WHEELBASES` of the shortest (:class:`fwds_kinematics.safety.SafetySpec`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from fwds_bringup.scenario.schema import Section
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.obstacles import CircleObstacle, Obstacle, PolygonObstacle
from fwds_kinematics.safety import SafetySpec
from fwds_kinematics.state import RobotParams

MARGIN_IN_WHEELBASES = 0.2
LOOKAHEAD_IN_WHEELBASES = 0.2
OBSTACLE_KINDS = ("circle", "polygon")


MAP_KEY = "map"


def inline_maps(document: Any, source: str) -> bool:
    """Replace each ``{map: FILE}`` of ``document``'s ``obstacles:`` by that file's
    obstacles (validated there; ``FILE`` relative to ``source``'s folder); whether there was
    one."""
    items = document.get("obstacles") if isinstance(document, dict) else None
    if not isinstance(items, list) or not any(_is_map(item) for item in items):
        return False
    inlined: list[object] = []
    for i, item in enumerate(items):
        if not _is_map(item):
            inlined.append(item)
            continue
        field = f"obstacles[{i}].{MAP_KEY}"
        name = item[MAP_KEY]
        if not isinstance(name, str) or not name:
            raise ConfigError(source, field, "the path of a YAML file of obstacles", name)
        path = Path(source).parent / name
        try:
            text = path.read_text(encoding="utf-8")
            found = yaml.safe_load(text)
        except (OSError, yaml.YAMLError) as error:
            raise ConfigError(source, field, "a readable YAML file with an obstacles: list",
                              f"{path} ({error})") from error
        root = Section(str(path), "", found)
        parse_obstacles(root, maps=False)  # its own errors name its file
        root.close()
        inlined.extend(root.sequence("obstacles", []))
    document["obstacles"] = inlined
    return True


def _is_map(item: object) -> bool:
    return isinstance(item, dict) and MAP_KEY in item and len(item) == 1


def parse_obstacles(root: Section, maps: bool = True) -> tuple[Obstacle, ...]:
    """The ``obstacles:`` list of ``root`` (none without); ``maps``: whether an error offers
    ``map`` among the kinds (a scenario's list may name maps, a map's may not)."""
    found: list[Obstacle] = []
    for i, item in enumerate(root.sequence("obstacles", [])):
        section = Section(root.source, f"obstacles[{i}]", item)
        kinds = [kind for kind in OBSTACLE_KINDS if section.has(kind)]
        if len(kinds) != 1:
            allowed = "exactly one of circle, polygon" + (", map" if maps else "")
            raise section.error("(kind)", allowed, kinds or "none")
        if kinds[0] == "circle":
            circle = section.section("circle")
            found.append(CircleObstacle(circle.number("x"), circle.number("y"),
                                        circle.number("radius", positive=True)))
            circle.close()
        else:
            found.append(_polygon(section))
        section.close()
    return tuple(found)


def _polygon(section: Section) -> PolygonObstacle:
    vertices = section.sequence("polygon", [])
    allowed = "3 or more [x, y] points (m) going counter-clockwise round a convex shape"
    points: list[tuple[float, float]] = []
    for vertex in vertices:
        if (not isinstance(vertex, list) or len(vertex) != 2
                or not all(isinstance(c, int | float) and not isinstance(c, bool)
                           and math.isfinite(c) for c in vertex)):
            raise section.error("polygon", allowed, vertex)
        points.append((float(vertex[0]), float(vertex[1])))
    try:
        return PolygonObstacle(tuple(points))
    except ValueError as error:
        raise section.error("polygon", allowed, f"{vertices} ({error})") from error


def parse_safety(root: Section, robots: list[RobotParams]) -> SafetySpec | None:
    """The ``safety:`` section of ``root`` (None without one; the filter runs only with
    ``enabled: true``)."""
    if not root.has("safety"):
        return None
    section = root.section("safety")
    enabled = section.flag("enabled", False)
    longest = max(robot.wheelbase for robot in robots)
    shortest = min(robot.wheelbase for robot in robots)
    spec = SafetySpec(
        section.number("margin", MARGIN_IN_WHEELBASES * longest, positive=True),
        section.number("gamma", 2.0, positive=True),
        section.number("lookahead", LOOKAHEAD_IN_WHEELBASES * shortest, positive=True),
        section.number("hold_time", 2.0, positive=True), enabled)
    section.close()
    return spec
