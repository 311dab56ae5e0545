"""Batch simulator throughput, in robot-steps per second (a leader and 2 followers).

Runs the default scenario's formation (front_point controller) for 1 scenario and for 1,000
scenarios at once (initial follower positions spread at random), on the scalar path (one
``simulate`` call per scenario, timed on a sample and extrapolated) and on the vectorised path
(one call with arrays of shape (1000,)), and prints both with their ratio.

    ./fwds-env python benchmarks/bench_batch.py [--steps N] [--scenarios B]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from fwds_bringup.scenario.scenario import Scenario, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import InitialState, Timing, simulate
from fwds_kinematics.state import Posture


def spread(scenario: Scenario, count: int, seed: int) -> InitialState:
    """The scenario's initial state with follower positions jittered by 0.3 m (1 sigma)."""
    rng = np.random.default_rng(seed)
    followers = tuple(
        Posture.of(p.x + rng.normal(0.0, 0.3, count), p.y + rng.normal(0.0, 0.3, count),
                   p.theta, p.phi)
        for p in scenario.initial.followers)
    return InitialState(scenario.initial.leader, followers)


def robot_steps_per_second(scenario: Scenario, initial: InitialState, timing: Timing,
                           batch: int) -> float:
    """Robot-steps/s of one ``simulate`` call on ``batch`` scenarios."""
    start = time.perf_counter()
    simulate(scenario.formation, initial, timing)
    elapsed = time.perf_counter() - start
    robots = 1 + len(scenario.formation.followers)
    return robots * batch * (timing.steps + 1) / elapsed


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="steps per run (dt = 0.01 s)")
    parser.add_argument("--scenarios", type=int, default=1000)
    parser.add_argument("--scalar-sample", type=int, default=10,
                        help="scalar runs actually timed for the many-scenario scalar figure")
    args = parser.parse_args()
    scenario = load_scenario(resolve("default"))
    timing = dataclasses.replace(scenario.timing, duration=args.steps * scenario.timing.dt)
    single = robot_steps_per_second(scenario, scenario.initial, timing, 1)
    many = spread(scenario, args.scenarios, seed=1)
    start = time.perf_counter()
    for i in range(args.scalar_sample):
        one = InitialState(many.leader, tuple(
            Posture.of(p.x[i], p.y[i], p.theta[i], p.phi[i]) for p in many.followers))
        simulate(scenario.formation, one, timing)
    scalar_many = (1 + len(many.followers)) * args.scalar_sample * (timing.steps + 1) / (
        time.perf_counter() - start)
    vector_many = robot_steps_per_second(scenario, many, timing, args.scenarios)
    print(f"batch throughput, leader + 2 followers, {timing.steps} steps of {timing.dt} s")
    print(f"{'case':<34} {'robot-steps/s':>14}")
    print(f"{'1 scenario, scalar':<34} {single:>14,.0f}")
    print(f"{f'{args.scenarios} scenarios, scalar (one by one)':<34} {scalar_many:>14,.0f}")
    print(f"{f'{args.scenarios} scenarios, vectorised':<34} {vector_many:>14,.0f}")
    print(f"vectorised / scalar ratio: {vector_many / scalar_many:.0f}x")


if __name__ == "__main__":
    main()
