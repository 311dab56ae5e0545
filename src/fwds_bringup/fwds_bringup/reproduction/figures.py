"""The reproduction's own figures, drawn from its runs: the simulation's position errors under
every law, Table 1 over our experiment run, and the jamming comparison's yaw rates and errors;
plus the panels :mod:`fwds_bringup.analysis.figures` draws for any run (Figure 4 and the steering
angles) for the runs the document shows.

matplotlib's object API on the Agg canvas, as :mod:`fwds_bringup.analysis.figures` draws.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fwds_bringup.analysis.figures import (
    held_intervals,
    increase_times,
    save_figure,
    write_figure4,
    write_steering,
)
from fwds_bringup.reproduction.facts import (
    EXPERIMENT,
    JAMMING,
    SIMULATION,
    Findings,
    Run,
    RunSpec,
    Table1Line,
    as_stated,
    controller_of,
    law_run,
    runs_of,
)
from fwds_bringup.reproduction.paper_data import TABLE1, TABLE1_FOLLOWERS
from fwds_kinematics.controllers import ControllerName

_DPI = 120


def _figure(rows: int, height: float) -> tuple[Figure, list[Axes]]:
    figure = Figure(figsize=(7.0, height), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots(rows, 1, squeeze=False, sharex=rows > 1)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return figure, list(axes)


def simulation_errors(runs: tuple[Run, ...], path: Path) -> None:
    """Each follower's position error (m, log scale) against time under every law, the
    convergence threshold, and a cross at each law's first blow-up."""
    followers = list(runs[0].data.followers)
    figure, axes = _figure(len(followers), 2.6 * len(followers) + 0.6)
    for ax, name in zip(axes, followers, strict=True):
        for i, run in enumerate(runs):
            series = run.data.followers[name]
            # A blown-up law's error can be 0 or not finite at a sample: log axes skip those.
            error = np.where(series.position_error > 0, series.position_error, np.nan)
            label = controller_of(run.scenario).name.value + (" (as stated)" if run.spec.controller
                                                     is None else "")
            ax.semilogy(series.time, error, color=f"C{i}", linewidth=1.1, label=label)
            hits = np.flatnonzero(series.blown_up)
            if hits.size:
                k = int(hits[0])
                ax.semilogy(series.time[k], error[k], "x", color=f"C{i}", markersize=9)
        ax.axhline(runs[0].scenario.convergence_threshold, color="0.5", linestyle="--",
                   linewidth=1.0, label="threshold")
        ax.set_title(f"{name}: position error (x: first blow-up)")
        ax.set_ylabel("position error (m)")
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time (s)")
    save_figure(figure, path, _DPI)


def table1_overlay(run: Run, lines: Sequence[Table1Line], path: Path) -> None:
    """Our experiment run's front-point paths up to Table 1's last time, with the table's
    points (circles, labelled with T) joined to our position at the same time (``lines``)."""
    figure, (ax,) = _figure(1, 6.0)
    data = run.data
    names = (data.leader, *TABLE1_FOLLOWERS)
    colours = dict(zip(names, ("k", "C0", "C1"), strict=True))
    end = TABLE1[-1].time
    for name in names:
        robot = data.robots[name]
        span = robot.time <= end
        ax.plot(robot.x[span], robot.y[span], color=colours[name], linewidth=1.2,
                label=f"{name} (ours)")
    for line in lines:
        row, ours = line.paper, line.ours
        for name, point, at in zip(names, (row.leader, row.follower1, row.follower2),
                                   (ours.leader, ours.follower1, ours.follower2), strict=True):
            ax.plot([point.x, at.x], [point.y, at.y], color=colours[name], linewidth=0.8,
                    alpha=0.6)
            ax.plot(point.x, point.y, "o", color=colours[name], markerfacecolor="none")
            ax.plot(at.x, at.y, ".", color=colours[name])
        ax.annotate(f"{row.time:g}", (row.leader.x, row.leader.y), textcoords="offset points",
                    xytext=(4, 4), fontsize="x-small")
    ax.plot([], [], "o", color="0.4", markerfacecolor="none", linestyle="none",
            label="Table 1 (T in s by the leader's)")
    ax.plot([], [], ".", color="0.4", linestyle="none", label="ours at the same T")
    ax.set_title("Table 1 over our experiment run (front points)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize="small")
    save_figure(figure, path, _DPI)


def jamming_yaw(run: Run, path: Path) -> None:
    """The jamming comparison's followers: yaw rate (rad/s) with jammed stretches shaded and
    jam events crossed, and position error (m, log scale) with the threshold."""
    figure, (yaw, error) = _figure(2, 6.0)
    for i, spec in enumerate(run.scenario.formation.followers):
        colour, name = f"C{i}", spec.name
        robot = run.data.robots[name]
        label = name if name == spec.robot.model.value else f"{name} ({spec.robot.model.value})"
        yaw.plot(robot.time, robot.yaw_rate, color=colour, linewidth=1.2, label=label)
        for k, (start, end) in enumerate(held_intervals(robot.car.time, robot.car.jammed)):
            yaw.axvspan(start, end, color=colour, alpha=0.15, linewidth=0,
                        label=f"{name} jammed" if k == 0 else None)
        jams = increase_times(robot.car.time, robot.car.jam_events)
        if jams.size:
            yaw.plot(jams, np.interp(jams, robot.time, robot.yaw_rate), "X", color=colour,
                     markersize=8, linestyle="none", label=f"{name} jam events")
        series = run.data.followers[name]
        error.semilogy(series.time, np.where(series.position_error > 0,
                                             series.position_error, np.nan),
                       color=colour, linewidth=1.2, label=label)
    error.axhline(run.scenario.convergence_threshold, color="0.5", linestyle="--",
                  linewidth=1.0, label="threshold")
    yaw.set_title("Yaw rate (a jammed car stops)")
    yaw.set_ylabel("yaw rate (rad/s)")
    yaw.legend(loc="best", fontsize="small")
    error.set_title("Position error")
    error.set_ylabel("position error (m)")
    error.set_xlabel("time (s)")
    error.legend(loc="best", fontsize="small")
    save_figure(figure, path, _DPI)


def write_all(runs: Mapping[RunSpec, Run], findings: Findings, docs: Path) -> None:
    """Write every figure of ``findings.figures`` under ``docs``."""
    paths = findings.figures
    simulation_errors(runs_of(runs, SIMULATION), docs / paths.simulation_errors)
    for run, panels in (
            (law_run(runs, SIMULATION, ControllerName(findings.figure4_run)),
             paths.simulation_panels),
            (as_stated(runs, EXPERIMENT), paths.experiment_panels)):
        folder = docs / Path(panels[0]).parent
        write_figure4(run.data, folder, threshold=run.scenario.convergence_threshold)
        write_steering(run.data, folder)
    table1_overlay(as_stated(runs, EXPERIMENT), findings.experiment.lines, docs / paths.table1)
    jamming = as_stated(runs, JAMMING)
    write_steering(jamming.data, docs / Path(paths.jamming_steering).parent)
    jamming_yaw(jamming, docs / paths.jamming_yaw)
