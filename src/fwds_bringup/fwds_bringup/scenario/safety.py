"""A scenario's ``obstacles:`` and ``safety:``, validated.

Layout (world frame, m)::

    obstacles:
      - {circle: {x: 10.0, y: 3.0, radius: 1.0}}
      - {polygon: [[12, -4], [14, -4], [14, -1.5], [12, -1.5]]}   # convex, counter-clockwise
    safety: {enabled: true, margin: 0.1, gamma: 2.0, lookahead: 0.1, hold_time: 2.0}

The filter runs with ``enabled: true`` (without, the section still asks for the separation
metrics, to study the scenario unfiltered); its ``margin`` defaults to
:data:`MARGIN_IN_WHEELBASES` of the longest robot, ``lookahead`` to
:data:`LOOKAHEAD_IN_WHEELBASES` of the shortest (:class:`fwds_kinematics.safety.SafetySpec`).
"""

from __future__ import annotations

import math

from fwds_bringup.scenario.schema import Section
from fwds_kinematics.obstacles import CircleObstacle, Obstacle, PolygonObstacle
from fwds_kinematics.safety import SafetySpec
from fwds_kinematics.state import RobotParams

MARGIN_IN_WHEELBASES = 0.2
LOOKAHEAD_IN_WHEELBASES = 0.2
OBSTACLE_KINDS = ("circle", "polygon")


def parse_obstacles(root: Section) -> tuple[Obstacle, ...]:
    """The ``obstacles:`` list of ``root`` (none without)."""
    found: list[Obstacle] = []
    for i, item in enumerate(root.sequence("obstacles", [])):
        section = Section(root.source, f"obstacles[{i}]", item)
        kinds = [kind for kind in OBSTACLE_KINDS if section.has(kind)]
        if len(kinds) != 1:
            raise section.error("(kind)", "exactly one of circle, polygon", kinds or "none")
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
