"""What every run leaves in its output directory: DIR/bag, DIR/metrics.json, DIR/fig4*.png.

The batch run writes its bag first and then computes metrics and figures *from the bag*, the
same way a run over DDS does, so both are analysed by one path.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fwds_bringup.figures import write_figure4
from fwds_bringup.metrics import DEFAULT_THRESHOLD, compute_metrics, write_metrics
from fwds_bringup.run_data import RunData, read_run
from fwds_bringup.scenario import Scenario, parse_scenario
from fwds_bringup.sim_bag import write_sim_bag
from fwds_kinematics.batch import SimResult
from fwds_kinematics.errors import ConfigError


@dataclass(frozen=True)
class RunSummary:
    """Where a run's outputs are and what its metrics say."""

    bag: Path
    metrics_file: Path
    figures: list[Path]
    metrics: dict[str, Any]

    @property
    def any_diverged(self) -> bool:
        """Whether any follower diverged."""
        return bool(self.metrics["any_diverged"])

    def table(self) -> str:
        """One line per follower: converged, convergence time, final error, peaks."""
        lines = [f"{'follower':<12} {'converged':<9} {'t_conv[s]':>9} {'final[m]':>10} "
                 f"{'max|nu|':>8} {'max|w|':>8} {'diverged':>8}"]
        for name, entry in self.metrics["followers"].items():
            t_conv = entry["convergence_time_s"]
            lines.append(
                f"{name:<12} {('yes' if entry['converged'] else 'no'):<9} "
                f"{'-' if t_conv is None else f'{t_conv:.2f}':>9} "
                f"{entry['final_position_error_m']:>10.2e} {entry['max_abs_nu']:>8.3f} "
                f"{entry['max_abs_omega']:>8.3f} {('yes' if entry['diverged'] else 'no'):>8}")
        return "\n".join(lines)


def prepare(out: Path, overwrite: bool) -> None:
    """Make ``out``; refuse to write over an earlier run's bag unless told to."""
    bag = out / "bag"
    if bag.exists():
        if not overwrite:
            raise ConfigError(str(out), "--out", "a directory without a bag (or --overwrite)",
                              str(bag))
        shutil.rmtree(bag)
    out.mkdir(parents=True, exist_ok=True)


def analyse(bag: Path, out: Path, threshold: float) -> RunSummary:
    """Metrics and figures from a recorded bag."""
    return _analysed(read_run(bag), bag, out, threshold)


def report(bag: Path, out: Path) -> RunSummary:
    """Metrics and figures from a bag alone, at the threshold of the scenario it carries."""
    run = read_run(bag)
    try:
        scenario = parse_scenario(run.scenario_yaml, f"{bag} (fwds.scenario)")
        threshold = scenario.convergence_threshold
    except ConfigError:  # a bag from another tool carries no scenario of ours
        threshold = DEFAULT_THRESHOLD
    out.mkdir(parents=True, exist_ok=True)
    return _analysed(run, bag, out, threshold)


def _analysed(run: RunData, bag: Path, out: Path, threshold: float) -> RunSummary:
    metrics = compute_metrics(run, threshold)
    metrics_file = out / "metrics.json"
    write_metrics(metrics, metrics_file)
    return RunSummary(bag, metrics_file, write_figure4(run, out), metrics)


def feasibility_warnings(result: SimResult) -> list[str]:
    """One line per follower whose reference was infeasible somewhere: what, and for how long."""
    dt = float(result.time[1] - result.time[0]) if result.time.size > 1 else 0.0
    lines = []
    for follower in result.followers:
        problems = follower.feasibility.problems()
        if problems:
            seconds = float(follower.infeasible.sum()) * dt
            lines.append(f"{follower.car.name}: {'; '.join(problems)} "
                         f"(infeasible for {seconds:.2f} s)")
    return lines


def write_all(scenario: Scenario, result: SimResult, out: Path) -> RunSummary:
    """Record a batch result as a bag, then analyse the bag."""
    bag = out / "bag"
    write_sim_bag(result, scenario.formation, scenario.name, scenario.text, bag)
    return analyse(bag, out, scenario.convergence_threshold)
