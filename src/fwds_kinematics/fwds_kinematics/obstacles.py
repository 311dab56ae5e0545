"""A scenario's static obstacles: circles and convex polygons in the world frame (m).

The safety filter (:mod:`fwds_kinematics.safety`) keeps each robot's discs clear of them by
the distance from a disc's centre to an obstacle's nearest point (:func:`nearest`): that
distance's square is a control barrier function whose gradient is the direction from that
point to the centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class CircleObstacle:
    """A disc of ``radius`` (m) about ``(x, y)`` (m)."""

    x: float
    y: float
    radius: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.x) and math.isfinite(self.y)
                and math.isfinite(self.radius) and self.radius > 0.0):
            raise ValueError(f"a circle needs a finite centre and a radius > 0, got {self}")


@dataclass(frozen=True)
class PolygonObstacle:
    """A convex polygon, its ``vertices`` ``((x, y), ...)`` (m) in counter-clockwise order."""

    vertices: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if len(self.vertices) < 3:
            raise ValueError(f"a polygon needs 3 or more vertices, got {len(self.vertices)}")
        if not all(math.isfinite(c) for vertex in self.vertices for c in vertex):
            raise ValueError("a polygon's vertices must be finite")
        count = len(self.vertices)
        for i in range(count):
            (ax, ay), (bx, by), (cx, cy) = (self.vertices[i], self.vertices[(i + 1) % count],
                                            self.vertices[(i + 2) % count])
            if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) <= 0.0:
                raise ValueError("a polygon's vertices must go counter-clockwise round a "
                                 f"convex shape; the turn at vertex {(i + 1) % count} is not "
                                 "to the left")


Obstacle = CircleObstacle | PolygonObstacle


def nearest(obstacle: Obstacle, x: float, y: float) -> tuple[float, float, float]:
    """The obstacle's point nearest ``(x, y)`` and the signed distance to it (m): > 0
    outside, <= 0 on or inside (then the point is the nearest on the boundary)."""
    if isinstance(obstacle, CircleObstacle):
        dx, dy = x - obstacle.x, y - obstacle.y
        reach = math.hypot(dx, dy)
        if reach == 0.0:
            return obstacle.x + obstacle.radius, obstacle.y, -obstacle.radius
        scale = obstacle.radius / reach
        return obstacle.x + dx * scale, obstacle.y + dy * scale, reach - obstacle.radius
    best = (math.inf, 0.0, 0.0)
    inside = True
    vertices = obstacle.vertices
    for (ax, ay), (bx, by) in zip(vertices, (*vertices[1:], vertices[0]), strict=True):
        ex, ey = bx - ax, by - ay
        if ex * (y - ay) - ey * (x - ax) < 0.0:
            inside = False
        s = min(max(((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
        px, py = ax + s * ex, ay + s * ey
        reach = math.hypot(x - px, y - py)
        if reach < best[0]:
            best = (reach, px, py)
    reach, px, py = best
    return px, py, -reach if inside else reach
