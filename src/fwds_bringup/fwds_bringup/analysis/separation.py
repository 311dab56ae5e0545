"""How close the robots came to one another and to the obstacles, from their recorded
postures: each car's footprint (a rectangle from its wheelbase, overhang and track,
:mod:`fwds_kinematics.safety`) at every leader sample, the distances by shapely.

Measured for a scenario with a ``safety:`` section or obstacles (a contact, a distance of 0 or
less, fails the run); on the true footprints, not the filter's discs.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from fwds_bringup.analysis.metrics_model import PairSeparation, SeparationMetrics
from fwds_bringup.analysis.series import RobotSeries, RunData
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.obstacles import CircleObstacle, Obstacle
from fwds_kinematics.safety import track
from fwds_kinematics.state import RobotParams


def _footprints(robot: RobotParams, series: RobotSeries, at: FloatArray) -> Any:
    """The car's footprint at each time of ``at`` (its sample at or before it)."""
    import shapely

    k = np.clip(np.searchsorted(series.time, at, side="right") - 1, 0, series.time.size - 1)
    x, y, theta = series.x[k], series.y[k], series.theta[k]
    back, ahead, half = -(robot.wheelbase + robot.wheel_radius), robot.wheel_radius, \
        0.5 * track(robot)
    body = np.array([(ahead, half), (back, half), (back, -half), (ahead, -half)])
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    corners_x = x[:, None] + c * body[None, :, 0] - s * body[None, :, 1]
    corners_y = y[:, None] + s * body[None, :, 0] + c * body[None, :, 1]
    return shapely.polygons(np.stack([corners_x, corners_y], axis=-1))


def _shape(obstacle: Obstacle) -> Any:
    import shapely

    if isinstance(obstacle, CircleObstacle):
        return shapely.Point(obstacle.x, obstacle.y).buffer(obstacle.radius, quad_segs=64)
    return shapely.Polygon(obstacle.vertices)


def separation_metrics(run: RunData, hold_times: dict[str, float]
                       ) -> SeparationMetrics | None:
    """Per pair of robots the least footprint separation, per follower the least clearance
    from the obstacles and its time in separation hold (``hold_times``, from its
    controller's modes), and the contacts (None for a scenario without ``safety:`` or
    obstacles)."""
    import shapely

    scenario = run.scenario
    if scenario is None or (scenario.formation.safety is None
                            and not scenario.formation.obstacles):
        return None
    formation = scenario.formation
    robots = {formation.leader.name: formation.leader.robot} | {
        f.name: f.robot for f in formation.followers}
    at = run.robots[run.leader].time
    prints = {name: _footprints(robot, run.robots[name], at) for name, robot in robots.items()}
    pairs: list[PairSeparation] = []
    contacts: list[str] = []
    for a, b in itertools.combinations(robots, 2):
        gaps = shapely.distance(prints[a], prints[b])
        k = int(np.argmin(gaps))
        pairs.append({"robots": [a, b], "min_separation_m": float(gaps[k]),
                      "at_s": float(at[k])})
        if gaps[k] <= 0.0:
            contacts.append(f"{a} and {b} touch at {at[k]:.2f} s")
    clearances: dict[str, float | None] = {}
    shapes = [_shape(obstacle) for obstacle in formation.obstacles]
    for name in (f.name for f in formation.followers):
        if not shapes:
            clearances[name] = None
            continue
        gaps = np.min([shapely.distance(prints[name], shape) for shape in shapes], axis=0)
        k = int(np.argmin(gaps))
        clearances[name] = float(gaps[k])
        if gaps[k] <= 0.0:
            contacts.append(f"{name} touches an obstacle at {at[k]:.2f} s")
    return {"safety_filter": formation.safety_filter is not None, "pairs": pairs,
            "min_clearance_m": clearances, "hold_time_s": hold_times, "contacts": contacts}
