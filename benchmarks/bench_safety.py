"""The safety filter's cost per follower step, beside the control step it follows, measured in
the same run, with the ratio; and a whole batch run of the shipped crossing with and without
the filter.

One call of :func:`fwds_kinematics.safety.filter_command` (building the barriers of N other
robots and M obstacles and, when the controller's command breaks one, the QP by DAQP) against
one :func:`fwds_kinematics.follower.control` (the front_point law on the feasible reference),
medians of many calls.

Writes the "safety" section of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_safety.py [--calls N] [--no-publish]
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import statistics
import time
from collections.abc import Callable

import numpy as np
from performance_page import publish_or_print, table

from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import simulate
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.follower import ControllerSpec, FollowerSpec, control, start
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.obstacles import CircleObstacle, Obstacle, PolygonObstacle
from fwds_kinematics.safety import Neighbour, SafetySpec, filter_command
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams

ROBOT = RobotParams(ModelKind.FWDS, 0.5)
SPEC = SafetySpec(margin=0.1, lookahead=0.1)
DT = 0.01


def _median_us(call: Callable[[], object], calls: int) -> float:
    times = []
    for _ in range(calls):
        begin = time.perf_counter()
        call()
        times.append(time.perf_counter() - begin)
    return statistics.median(times) * 1e6


def _neighbours(count: int, near: bool) -> list[Neighbour]:
    """``count`` robots in a ring round the follower, near enough to bind or far off."""
    reach = 1.2 if near else 20.0
    return [Neighbour(f"n{i}", ROBOT, LeaderMotion(
        Posture.of(reach * np.cos(2 * np.pi * i / count), reach * np.sin(2 * np.pi * i / count),
                   0.0, 0.0), np.asarray(0.5), np.asarray(0.0), ROBOT.wheelbase), 0.5)
        for i in range(count)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--no-publish", action="store_true")
    args = parser.parse_args()
    law = LAWS[ControllerName.FRONT_POINT]
    spec = FollowerSpec("follower", ROBOT, Slot(1.9, 0.0),
                        ControllerSpec(ControllerName.FRONT_POINT, law.gains_type(),
                                       law.default_reference))
    leader = LeaderMotion(Posture.of(2.0, 0.0, 0.0, 0.0), np.asarray(1.0), np.asarray(0.0),
                          0.5)
    own = Posture.of(0.0, 0.1, 0.0, 0.0)
    memory = start(spec, leader, own)
    baseline = _median_us(lambda: control(spec, memory, leader, own, DT), args.calls)
    wall = PolygonObstacle(((3.0, -3.0), (4.0, -3.0), (4.0, 3.0), (3.0, 3.0)))
    posts = [CircleObstacle(-3.0, 3.0 * k, 0.5) for k in range(-1, 2)]
    rows = []
    cases: list[tuple[str, list[Neighbour], list[Obstacle]]] = [
        ("2 robots far off, no obstacle", _neighbours(2, False), []),
        ("2 robots near, binding", _neighbours(2, True), []),
        ("9 robots near, binding", _neighbours(9, True), []),
        ("2 robots near, a wall and 3 posts", _neighbours(2, True), [wall, *posts])]
    for label, neighbours, obstacles in cases:
        cost = _median_us(functools.partial(filter_command, SPEC, ROBOT, own,
                                            DriveInput.of(2.0, 0.5), neighbours, obstacles,
                                            DT), args.calls)
        rows.append([label, f"{cost:.0f}", f"{cost / baseline:.2f}"])
    scenario = load_scenario(resolve("crossing"))
    safety = scenario.formation.safety
    assert safety is not None  # the shipped crossing names its filter
    runs = []
    for enabled in (False, True):
        formation = dataclasses.replace(scenario.formation,
                                        safety=dataclasses.replace(safety, enabled=enabled))
        begin = time.perf_counter()
        simulate(formation, scenario.initial, scenario.timing)
        runs.append(time.perf_counter() - begin)
    body = "\n\n".join([
        f"One follower step: the control step (front_point, feasible reference) takes "
        f"{baseline:.0f} µs (median of {args.calls}); the filter after it:",
        table(["neighbours and obstacles", "filter µs", "per control step"], rows),
        f"The shipped `crossing` ({scenario.timing.steps} steps, two followers) on numpy: "
        f"{runs[0]:.2f} s without the filter, {runs[1]:.2f} s with it "
        f"(a ratio of {runs[1] / runs[0]:.2f})."])
    publish_or_print("safety", body, args.no_publish)


if __name__ == "__main__":
    main()
