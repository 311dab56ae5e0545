"""What every run leaves in its output directory: DIR/bag, DIR/metrics.json, DIR/fig4*.png,
DIR/fig_steering.png; and what ``fwds report`` writes from one or several bags.

The batch run writes its bag first and then computes metrics and figures *from the bag*, the
same way a run over DDS does, so both are analysed by one path (:func:`analyse`).
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fwds_bringup.analysis.figures import FigureWorkers, figure_jobs, write_comparison
from fwds_bringup.analysis.metrics import (
    compute_metrics,
    convergence_threshold,
    held_time,
    write_metrics,
)
from fwds_bringup.analysis.metrics_model import Metrics
from fwds_bringup.analysis.report_page import PageRun, write_pages
from fwds_bringup.analysis.run_data import BatchTap, read_run
from fwds_bringup.analysis.series import RunData
from fwds_bringup.bag.batch_writer import write_sim_bag
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.scenario.scenario import Scenario
from fwds_kinematics.batch import SimResult
from fwds_kinematics.errors import ConfigError


@dataclass(frozen=True)
class RunSummary:
    """Where a run's outputs are and what its metrics say."""

    bag: Path
    metrics_file: Path
    figures: list[Path]
    """Empty when figures were not asked for."""
    metrics: Metrics

    @property
    def any_diverged(self) -> bool:
        """Whether any follower diverged."""
        return self.metrics["any_diverged"]

    @property
    def contacts(self) -> list[str]:
        """Each contact between robots or with an obstacle, in words."""
        separation = self.metrics.get("separation")
        return [] if separation is None else separation["contacts"]

    @property
    def failed(self) -> bool:
        """Whether a follower diverged or anything touched."""
        return self.any_diverged or bool(self.contacts)

    def table(self) -> str:
        """One line per follower: converged, convergence time, final error, peaks."""
        lines = [f"{'follower':<12} {'converged':<9} {'t_conv[s]':>9} {'final[m]':>10} "
                 f"{'max|nu|':>8} {'max|w|':>8} {'diverged':>8}"]
        for name, entry in self.metrics["followers"].items():
            lines.append(
                f"{name:<12} {('yes' if entry['converged'] else 'no'):<9} "
                f"{_number(entry['convergence_time_s'], '.2f'):>9} "
                f"{_number(entry['final_position_error_m'], '.2e'):>10} "
                f"{_number(entry['max_abs_nu'], '.3f'):>8} "
                f"{_number(entry['max_abs_omega'], '.3f'):>8} "
                f"{('yes' if entry['diverged'] else 'no'):>8}")
        lines += [f"contact: {contact}" for contact in self.contacts]
        return "\n".join(lines)

    def notes(self) -> list[str]:
        """What the metrics passed over, follower by follower: the samples that were not
        finite, on which topic and field, when and why."""
        return [f"{name}: {record['samples']} samples of {record['field']} on "
                f"{record['topic']} from {record['first_time_s']:.2f} to "
                f"{record['last_time_s']:.2f} s, {record['reason']}: left out of its metrics"
                for name, entry in self.metrics["followers"].items()
                for record in entry["non_finite"]]


def _number(value: float | None, form: str) -> str:
    return "-" if value is None else format(value, form)


def preload_figures() -> None:
    """Import matplotlib's backend now (while a forked simulation runs, say), not with the
    first figure."""
    import matplotlib.backends.backend_agg  # noqa: F401


def analyse(bag: Path, out: Path, threshold: float, *, figures: bool = True) -> RunSummary:
    """Metrics and (if ``figures``) figures from a recorded bag."""
    with _workers(figures) as workers:
        return _analysed(read_run(bag), bag, out, threshold, workers)


def _workers(figures: bool) -> contextlib.AbstractContextManager[FigureWorkers | None]:
    """The figure workers a command draws with (None without figures), to be made before it
    reads its bags: they import matplotlib meanwhile."""
    return FigureWorkers(figure_jobs()) if figures else contextlib.nullcontext()


def _analysed(run: RunData, bag: Path, out: Path, threshold: float,
              workers: FigureWorkers | None) -> RunSummary:
    metrics = compute_metrics(run, threshold)
    metrics_file = RunDirectory(out).metrics
    write_metrics(metrics, metrics_file)
    drawn = [] if workers is None else workers.write_run(run, out, threshold=threshold)
    return RunSummary(bag, metrics_file, drawn, metrics)


LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
"""What a report label may be: it names a directory of the report."""


@dataclass(frozen=True)
class ReportSummary:
    """What ``fwds report`` wrote: each bag's run summary by label (its outputs in DIR with
    one bag, in DIR/<label> with several), the comparison figures (several bags), the pages,
    and warnings (bags cut short, bags without their scenario)."""

    runs: dict[str, RunSummary]
    comparison: list[Path]
    pages: list[Path]
    warnings: list[str]

    @property
    def failed(self) -> bool:
        """Whether any follower of any bag diverged or anything in it touched."""
        return any(summary.failed for summary in self.runs.values())

    def table(self) -> str:
        """Each bag's :meth:`RunSummary.table`, under its label when there are several."""
        if len(self.runs) == 1:
            return next(iter(self.runs.values())).table()
        return "\n\n".join(f"{label}:\n{summary.table()}"
                            for label, summary in self.runs.items())


def default_labels(bags: Sequence[Path]) -> list[str]:
    """A label per bag: the run directory's name for a bag ``<run>/bag`` (as ``fwds sim`` and
    ``fwds run`` write it), else the bag's own name without ``.mcap``; characters a directory
    name should not have become ``_``, and repeats get ``-2``, ``-3``, ... ."""
    labels: list[str] = []
    for bag in bags:
        path = bag.resolve()
        recorded = RunDirectory.of_bag(path)
        name = recorded.root.name if recorded.bag == path and recorded.root.name else path.stem
        label = re.sub(r"[^A-Za-z0-9._-]", "_", name).lstrip("._-") or "bag"
        unique, n = label, 1
        while unique in labels:
            n += 1
            unique = f"{label}-{n}"
        labels.append(unique)
    return labels


def check_labels(labels: Sequence[str], bags: Sequence[Path]) -> None:
    """Refuse ``--label`` values that do not match the bags one to one or cannot name a
    directory (:data:`LABEL`), with a :class:`ConfigError` naming the option."""
    if len(labels) != len(bags):
        raise ConfigError("fwds report", "--label", f"one label per bag ({len(bags)})",
                          list(labels))
    for label in labels:
        if not LABEL.fullmatch(label):
            raise ConfigError("fwds report", "--label",
                              "letters, digits, '.', '_' or '-', starting with a letter or "
                              "digit", label)
    if len(set(labels)) != len(labels):
        raise ConfigError("fwds report", "--label", "distinct labels", list(labels))


def _controllers(run: RunData) -> str:
    """The followers' controllers as the bag's scenario states them."""
    scenario = run.scenario
    if scenario is None:
        return "unknown"
    names = {f.name: f.controller.name.value for f in scenario.formation.followers}
    if len(set(names.values())) == 1:
        return next(iter(names.values()))
    return ", ".join(f"{robot}: {law}" for robot, law in names.items())


def _robots(run: RunData) -> str:
    """Every robot with its car model, as the bag's scenario states them (else names only)."""
    scenario = run.scenario
    if scenario is None:
        return ", ".join(run.robots)
    formation = scenario.formation
    cars = [(formation.leader.name, formation.leader.robot),
            *((f.name, f.robot) for f in formation.followers)]
    return ", ".join(f"{name} ({robot.model.value})" for name, robot in cars)


def _warnings(run: RunData) -> list[str]:
    lines = []
    if run.truncation is not None:
        lines.append(f"{run.bag}: {run.truncation.text()}; reported up to t = "
                     f"{run.end_time:.3f} s")
    if not run.scenario_name:
        lines.append(f"{run.bag}: the bag carries no scenario (no metadata.yaml): convergence "
                     f"threshold {convergence_threshold(run):g} m, limits unknown")
    return lines


def report(bags: Sequence[Path], out: Path, labels: Sequence[str] | None = None, *,
           figures: bool = True) -> ReportSummary:
    """Metrics and figures from bags alone, each at the threshold of the scenario it carries,
    and the report pages; with several bags each one's outputs go to ``out/<label>`` and the
    comparison figures to ``out``. Every bag is read before anything is written. Without
    ``figures``, metrics and pages only (the pages then have no figure sections).

    Raises :class:`~fwds_bringup.bag.errors.BagError` for a missing, damaged or incomplete bag
    and :class:`ConfigError` for bad ``labels``.
    """
    labels = list(labels) if labels is not None else default_labels(bags)
    check_labels(labels, bags)
    with _workers(figures) as workers:
        runs = [read_run(bag) for bag in bags]
        out.mkdir(parents=True, exist_ok=True)
        single = len(runs) == 1
        summaries = {label: _analysed(run, run.bag, out if single else out / label,
                                      convergence_threshold(run), workers)
                     for label, run in zip(labels, runs, strict=True)}
    labelled = list(zip(labels, runs, strict=True))
    comparison = [] if single or not figures else write_comparison(labelled, out)
    page_runs = [PageRun(label, run.bag, run.scenario_name, _controllers(run), _robots(run),
                         summary.metrics,
                         "" if run.truncation is None else run.truncation.text(),
                         summary.figures)
                 for (label, summary), run in zip(summaries.items(), runs, strict=True)]
    warnings = [line for run in runs for line in _warnings(run)]
    return ReportSummary(summaries, comparison, write_pages(page_runs, comparison, out),
                         warnings)


def feasibility_warnings(result: SimResult) -> list[str]:
    """One line per follower whose reference was infeasible or stalled somewhere: what, and for
    how long (s) each, as metrics.json times a flag (:func:`held_time`: the last sample holds
    for no time)."""
    lines = []
    for follower in result.followers:
        problems = follower.feasibility.problems()
        if problems:
            # A stall is no infeasibility (the follower can hold still) but has its own time.
            spans = [f"{what} for {held_time(result.time, flag):.2f} s"
                     for what, flag in (("infeasible", follower.infeasible),
                                        ("stalled", follower.feasibility.stalled))
                     if np.any(flag)]
            lines.append(f"{follower.car.name}: {'; '.join(problems)} ({', '.join(spans)})")
    return lines


def write_all(scenario: Scenario, result: SimResult, out: Path, *,
              figures: bool = True) -> RunSummary:
    """Record a batch result as a bag, then analyse what the bag holds (figures if
    ``figures``), collected as it is written."""
    bag = RunDirectory(out).bag
    tap = BatchTap(bag)
    with _workers(figures) as workers:
        write_sim_bag(result, scenario.formation, scenario.name, scenario.text, bag, tap=tap)
        return _analysed(tap.run(scenario.name, scenario.text), bag, out,
                         scenario.convergence_threshold, workers)
