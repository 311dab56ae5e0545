"""Controllers x scenarios: the table behind the README's choice of default controller.

Each shipped formation scenario is run with every controller at its default gains (and once
as the scenario file states it), through the same path as ``fwds sim`` (bag, then metrics from
the bag), and summarised as a Markdown table: converged (all followers under the threshold to
the end), the slowest follower's convergence time, peak |nu| and |omega|, blow-ups.

    ./fwds-env python benchmarks/controller_table.py [--scenarios a,b,...] [--jobs 2]
"""

from __future__ import annotations

import argparse
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from fwds_bringup.analysis.metrics_model import Metrics
from fwds_bringup.analysis.pipeline import write_all
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import simulate
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.follower import ControllerSpec

SCENARIOS = ("paper_simulation", "paper_experiment", "circle_10m_5ms", "circle_1m",
             "straight_line", "figure_eight", "default")
AS_STATED = "as stated"


def run(scenario_name: str, controller: str) -> Metrics:
    """Metrics of one scenario under one controller (or as its file states)."""
    scenario = load_scenario(resolve(scenario_name))
    if controller != AS_STATED:
        name = ControllerName(controller)
        law = LAWS[name]
        scenario = scenario.with_controller(
            ControllerSpec(name, law.gains_type(), law.default_reference))
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    with tempfile.TemporaryDirectory() as out:
        return write_all(scenario, result, Path(out)).metrics


def _peak(values: list[float | None]) -> str:
    """The largest of ``values`` to two decimals; "-" if one is null (it was not finite)."""
    known = [value for value in values if value is not None]
    return f"{max(known):.2f}" if known and len(known) == len(values) else "-"


def row(scenario: str, controller: str, metrics: Metrics) -> str:
    """One Markdown table row."""
    followers = metrics["followers"].values()
    converged = all(f["converged"] for f in followers)
    slowest = _peak([f["convergence_time_s"] for f in followers]) if converged else "-"
    nu = _peak([f["max_abs_nu"] for f in followers])
    omega = _peak([f["max_abs_omega"] for f in followers])
    blow_ups = [t for f in followers if (t := f["first_blow_up_time_s"]) is not None]
    blow = f"at {min(blow_ups):.2f} s" if blow_ups else "no"
    return (f"| {scenario} | {controller} | {'yes' if converged else 'no'} | {slowest} | "
            f"{nu} | {omega} | {blow} |")


def main() -> None:
    """Run every pair and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    controllers = [AS_STATED, *(name.value for name in ControllerName)]
    pairs = [(s, c) for s in args.scenarios.split(",") for c in controllers]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run, *zip(*pairs, strict=True)))
    print("| scenario | controller | converged | t_conv (s) | max abs nu (m/s) | "
          "max abs omega (rad/s) | blow-up |")
    print("|---|---|---|---|---|---|---|")
    for (scenario, controller), metrics in zip(pairs, results, strict=True):
        print(row(scenario, controller, metrics))


if __name__ == "__main__":
    main()
