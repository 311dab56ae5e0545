"""The Python API: what the ``fwds`` command does, for a notebook or a script (docs/api.md).

Each function is one step of a verb, over the same code: load a scenario, simulate it in
memory, record and analyse it as ``fwds sim`` does, read any bag into typed series, compute
its metrics, draw a figure, report on several bags, and run a scenario over DDS as ``fwds
run`` does. Heavy libraries load on first use: matplotlib with the first figure, rclpy with
the first run over DDS.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from fwds_bringup.analysis.metrics import DEFAULT_THRESHOLD
from fwds_bringup.analysis.metrics import compute_metrics as _metrics
from fwds_bringup.analysis.metrics_model import Metrics
from fwds_bringup.analysis.pipeline import ReportSummary, RunSummary, write_all
from fwds_bringup.analysis.pipeline import report as _report
from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.analysis.series import RunData
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.launch.options import HostOptions, RunOptions
from fwds_bringup.scenario.scenario import Scenario
from fwds_bringup.scenario.shipped import shipped_names
from fwds_bringup.verbs.common import load
from fwds_kinematics.batch import SimResult
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine, run
from fwds_kinematics.controllers import ControllerName

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from fwds_bringup.dds.orchestrator import RunResult

__all__ = ["FIGURES", "ControllerName", "Engine", "HostOptions", "Metrics", "ReportSummary",
           "RunData", "RunOptions", "RunSummary", "Scenario", "SimResult", "figure", "metrics",
           "read_run", "record", "report", "run_over_dds", "scenario", "shipped", "simulate"]

FIGURES = ("trajectories", "velocities", "position_error", "heading_error", "steering")
"""The panels :func:`figure` draws: the paper's Figure 4 a-d and the steering angles."""


def shipped() -> list[str]:
    """The shipped scenarios' names."""
    return shipped_names()


def scenario(name_or_path: str | Path, controller: ControllerName | None = None) -> Scenario:
    """A shipped scenario by name, or a scenario file, validated (a :class:`ConfigError` names
    the file and the field); ``controller``: every follower on that law at its default
    gains."""
    return load(str(name_or_path), None if controller is None else controller.value)


def simulate(run_scenario: Scenario, engine: Engine = DEFAULT_ENGINE,
             notice: Callable[[str], None] | None = None) -> SimResult:
    """The batch run of ``run_scenario``, in memory: every sample of every robot. The compiled
    engine falls back to numpy where it cannot run (links), telling ``notice``."""
    return run(engine, run_scenario.formation, run_scenario.initial, run_scenario.timing,
               notice, run_scenario.links)


def record(run_scenario: Scenario, result: SimResult, out: Path, *, overwrite: bool = False,
           figures: bool = True) -> RunSummary:
    """What ``fwds sim`` writes of a batch ``result`` into ``out``: the bag, metrics.json and
    (``figures``) the PNGs."""
    RunDirectory(out).prepare(overwrite)
    return write_all(run_scenario, result, out, figures=figures)


def metrics(run_data: RunData) -> Metrics:
    """metrics.json of a run read from its bag (:func:`read_run`), at the convergence
    threshold of the scenario it carries."""
    given = run_data.scenario
    return _metrics(run_data) if given is None else _metrics(run_data,
                                                             given.convergence_threshold)


def figure(name: str, run_data: RunData) -> Figure:
    """One panel of :data:`FIGURES` of a run, as a matplotlib figure (not saved)."""
    from fwds_bringup.analysis import figures as drawn

    files = dict(zip(FIGURES, drawn.RUN_FIGURES, strict=True))
    if name not in files:
        msg = f"no figure {name!r}; the figures are {', '.join(FIGURES)}"
        raise ValueError(msg)
    given = run_data.scenario
    threshold = DEFAULT_THRESHOLD if given is None else given.convergence_threshold
    return drawn.run_figure(files[name], run_data, threshold)


def report(bags: Sequence[Path], out: Path, labels: Sequence[str] | None = None, *,
           figures: bool = True) -> ReportSummary:
    """What ``fwds report`` writes of ``bags`` into ``out``."""
    return _report(bags, out, labels, figures=figures)


def run_over_dds(run_scenario: Scenario, options: RunOptions) -> RunResult:
    """``run_scenario`` over DDS as ``fwds run`` runs it, one process per node, recorded and
    analysed into ``options.out``. Call it in a process that has not started DDS yet."""
    from fwds_bringup.dds.orchestrator import run as run_nodes

    return run_nodes(run_scenario, options)
