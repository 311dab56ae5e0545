"""``fwds reproduce``: the paper reproduced, as DOCS_DIR/reproduction.md and its figures.

The imperative shell of the reproduction. It runs the plan (:func:`plan`: the shipped
scenarios ``paper_simulation``, ``paper_experiment`` and ``jamming_comparison`` under the
controllers to compare) the way ``fwds sim`` does, in a temporary directory each: simulate,
write the bag, read the run back from the bag and compute its metrics. The findings
(:func:`fwds_bringup.reproduction.facts.summarise`) and the Markdown
(:func:`fwds_bringup.reproduction.text.render`) are pure functions of those runs; the figures
(:mod:`fwds_bringup.reproduction.figures`) are drawn from the same runs.
"""

from __future__ import annotations

import importlib.metadata
import multiprocessing
import os
import tempfile
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np

from fwds_bringup.analysis import figures
from fwds_bringup.analysis.metrics import compute_metrics
from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.bag.batch_writer import write_sim_bag
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.reproduction import figures as reproduction_figures
from fwds_bringup.reproduction.facts import (
    EXPERIMENT,
    JAMMING,
    SIMULATION,
    Findings,
    Run,
    RunSpec,
    controller_of,
    figure_paths,
    summarise,
)
from fwds_bringup.reproduction.paper_data import TABLE1
from fwds_bringup.reproduction.text import render
from fwds_bringup.scenario.scenario import Scenario, default_controller, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE
from fwds_kinematics.compiled.engine import run as simulate_on
from fwds_kinematics.controllers import CLOSED_FORM_LAWS, ControllerName

DOCUMENT = "reproduction.md"
"""The document's file name in DOCS_DIR."""
FIGURE_DIR = "reproduction"
"""The figures' folder in DOCS_DIR."""

PRINTED_LAW_BOUND_S = 30.0
"""How long the paper's printed law runs at most (s): it blows up within seconds (docs/math.md),
and past that only its saturated commands are left to integrate."""


@dataclass(frozen=True)
class Reproduction:
    """What one regeneration made: the runs, the findings drawn from them and the Markdown."""

    runs: Mapping[RunSpec, Run]
    findings: Findings
    markdown: str


def plan() -> tuple[RunSpec, ...]:
    """Every run of the document, the longest first (so two workers finish together).

    The simulation and the experiment each run as their file states and under every other law
    at its default gains. The experiment runs for Table 1's span (its last row's time: the
    paper reports nothing later; the scenario file drives two laps); the printed law runs for
    at most :data:`PRINTED_LAW_BOUND_S`; anything else runs for the scenario's duration.
    """
    runs = []
    for scenario_name, span in ((EXPERIMENT, TABLE1[-1].time), (SIMULATION, None)):
        stated = controller_of(load_scenario(resolve(scenario_name))).name
        runs.append(RunSpec(scenario_name, None, _bound(stated, span)))
        runs.extend(RunSpec(scenario_name, name, _bound(name, span))
                    for name in CLOSED_FORM_LAWS if name is not stated)
        if scenario_name == EXPERIMENT:
            runs.append(RunSpec(JAMMING, None, None))
    return tuple(runs)


def _bound(name: ControllerName, span: float | None) -> float | None:
    return PRINTED_LAW_BOUND_S if name is ControllerName.PAPER else span


def scenario_of(spec: RunSpec) -> Scenario:
    """The shipped scenario of ``spec`` with its controller and its run length applied."""
    scenario = load_scenario(resolve(spec.scenario))
    if spec.controller is not None:
        scenario = scenario.with_controller(default_controller(spec.controller))
    if spec.duration is not None and spec.duration < scenario.timing.duration:
        scenario = scenario.with_duration(spec.duration)
    return scenario


def execute(spec: RunSpec) -> Run:
    """One run on ``fwds sim``'s path (batch, bag, analysis from the bag) in a temporary
    directory; the bag is gone afterwards, its contents are in the returned run."""
    scenario = scenario_of(spec)
    result = simulate_on(DEFAULT_ENGINE, scenario.formation, scenario.initial, scenario.timing)
    with tempfile.TemporaryDirectory(prefix="fwds-reproduce-") as folder:
        bag = RunDirectory(Path(folder)).bag
        write_sim_bag(result, scenario.formation, scenario.name, scenario.text, bag)
        data = read_run(bag)
    return Run(spec, scenario, data, compute_metrics(data, scenario.convergence_threshold))


def run_all(specs: tuple[RunSpec, ...], jobs: int) -> dict[RunSpec, Run]:
    """Execute ``specs`` on ``jobs`` worker processes (in this process for one).

    The workers import the caller's main module again, as Python's non-fork start methods do:
    a script calling this needs the ``if __name__ == "__main__":`` guard.
    """
    if jobs <= 1:
        return {spec: execute(spec) for spec in specs}
    # forkserver: the workers start from a clean process, not a fork of whatever this one holds.
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(jobs, mp_context=context) as pool:
        return dict(zip(specs, pool.map(execute, specs), strict=True))


def default_jobs() -> int:
    """Worker processes: two at most (the machine this targets has two cores)."""
    return max(1, min(2, os.cpu_count() or 1))


def versions() -> tuple[tuple[str, str], ...]:
    """The versions the document's numbers and figures depend on (all pinned)."""
    return (("fwds", importlib.metadata.version("fwds_bringup")), ("numpy", np.__version__),
            ("matplotlib", matplotlib.__version__))


def reproduce(docs: Path, jobs: int | None = None) -> Reproduction:
    """Run the plan and write ``docs/reproduction.md`` and ``docs/reproduction/*.png``.

    Figures left from an earlier regeneration in ``docs/reproduction`` are removed first, so
    the folder holds exactly what the document links.
    """
    runs = run_all(plan(), default_jobs() if jobs is None else jobs)
    panels = (figures.TRAJECTORIES, figures.VELOCITIES, figures.POSITION_ERROR,
              figures.HEADING_ERROR)
    findings = summarise(runs, figure_paths(FIGURE_DIR, panels, figures.STEERING), versions())
    markdown = render(findings)
    figure_dir = docs / FIGURE_DIR
    if figure_dir.is_dir():
        for stale in figure_dir.rglob("*.png"):
            stale.unlink()
    reproduction_figures.write_all(runs, findings, docs)
    (docs / DOCUMENT).write_text(markdown, encoding="utf-8")
    return Reproduction(runs, findings, markdown)
