"""A run's figures from its :class:`~fwds_bringup.analysis.series.RunData`: the paper's
Figure 4 as
four PNGs (trajectories, speeds, position and heading errors), the steering angles, and the
same panels for several runs side by side.

Each panel has a function returning its :class:`~matplotlib.figure.Figure` (for inspection or
other documents) and is written by ``write_*``. Drawn with matplotlib's object API on the Agg
canvas: no pyplot, so no global figure state and nothing to close; each figure is freed with
its last reference. Artists that mark events carry a ``gid`` (``<kind>:<robot>``, kinds below)
so they can be found in the figure and in an SVG export.

matplotlib is imported by the first figure drawn, not with this module: the report page and
``--no-figures`` runs use its names without paying for matplotlib (about 0.5 s).
"""

from __future__ import annotations

import itertools
import math
import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fwds_bringup.analysis.metrics import DEFAULT_THRESHOLD, convergence_threshold
from fwds_bringup.analysis.series import RobotSeries, RunData
from fwds_kinematics.arrays import BoolArray, FloatArray, IntArray
from fwds_kinematics.obstacles import CircleObstacle
from fwds_kinematics.state import ModelKind

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

TRAJECTORIES = "fig4a_trajectories.png"
VELOCITIES = "fig4b_velocities.png"
POSITION_ERROR = "fig4c_position_error.png"
HEADING_ERROR = "fig4d_heading_error.png"
STEERING = "fig_steering.png"
COMPARE_TRAJECTORIES = "compare_trajectories.png"
COMPARE_POSITION_ERROR = "compare_position_error.png"
COMPARE_HEADING_ERROR = "compare_heading_error.png"
COMPARE_STEERING = "compare_steering.png"

RIGHT_ANGLE_GID = "right-angle"
"""The ±90° lines of the steering panel: where the chained form and a conventional car fail."""
STEER_LIMIT_GID = "steer-limit"
JAM_ANGLE_GID = "jam-angle"
SATURATED_GID = "saturated"
FRAME_SWITCH_GID = "frame-switch"
JAM_GID = "jam"
EVENT_GID = "event"
"""The vertical lines of the time panels at the scenario's events (``event:<kind>``)."""

FOOTPRINTS = 5
"""Car footprints drawn along each trajectory, evenly spaced in samples (start and end)."""
_BODY_WIDTH = 0.3
"""Footprint width as a fraction of the wheelbase."""
_DPI = 150
_SIZE = (6.4, 4.8)
_FOLLOWER_STYLES = ("-", "--", ":", "-.")
"""Line styles telling a run's followers apart where colour tells the runs apart."""

Labelled = Sequence[tuple[str, RunData]]
"""Runs to compare, each with the label it is shown under."""


def estimated_wheelbase(robot: RobotSeries) -> float | None:
    """The wheelbase ``d`` (m) implied by the odometry, or None if the car never turned.

    The bag carries no geometry; the topic contract's twist has ``angular.z = V sin(phi) / d``
    for both car models, so ``d = V sin(phi) / theta'`` wherever the car turns.
    """
    lateral = robot.speed * np.sin(robot.phi)
    turning = (np.abs(robot.yaw_rate) > 1e-6) & (np.abs(lateral) > 1e-6)
    if not np.any(turning):
        return None
    return float(np.median(lateral[turning] / robot.yaw_rate[turning]))


def held_intervals(time: FloatArray, flag: BoolArray) -> list[tuple[float, float]]:
    """The intervals (s) where ``flag`` holds, each sample's value held until the next sample
    (as :mod:`fwds_bringup.analysis.metrics` counts saturation time); the last sample ends there."""
    edges = np.diff(np.concatenate(([False], flag, [False])).astype(np.int8))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    last = time.size - 1
    return [(float(time[int(s)]), float(time[min(int(e), last)]))
            for s, e in zip(starts, ends, strict=True)]


def increase_times(time: FloatArray, count: IntArray) -> FloatArray:
    """The stamps (s) at which a cumulative ``count`` (frame switches, jam events) went up."""
    return time[np.flatnonzero(np.diff(count) > 0) + 1]


def _label(run: RunData, name: str) -> str:
    return name if name != run.leader or "leader" in name else f"{name} (leader)"


def _colours(run: RunData) -> dict[str, str]:
    """The leader in black, the followers in matplotlib's default cycle, in every panel."""
    followers = [name for name in run.robots if name != run.leader]
    return {run.leader: "k", **{name: f"C{i}" for i, name in enumerate(followers)}}


def _figure(rows: int = 1, columns: int = 1, *, sharex: bool = False) -> tuple[Figure,
                                                                               list[Axes]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(_SIZE[0] * columns, _SIZE[1] * rows), layout="constrained")
    FigureCanvasAgg(figure)
    grid = figure.subplots(rows, columns, squeeze=False, sharex=sharex)
    return figure, [axes for row in grid for axes in row]


def _dress(axes: Axes, title: str, xlabel: str, ylabel: str) -> Axes:
    axes.set_title(title)
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    return axes


def _single(title: str, xlabel: str, ylabel: str) -> tuple[Figure, Axes]:
    figure, (axes,) = _figure()
    return figure, _dress(axes, title, xlabel, ylabel)


def _legend(axes: Axes) -> None:
    if axes.get_legend_handles_labels()[1]:
        axes.legend(loc="best", fontsize="small")


def save_figure(figure: Figure, path: Path, dpi: int = _DPI) -> Path:
    """Write ``figure`` as a PNG at ``path`` (its folder made if need be), without metadata:
    the file's bytes depend on the drawing only, not on the matplotlib version."""
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=dpi, metadata={"Software": None})
    return path


def _footprints(axes: Axes, robot: RobotSeries, colour: str) -> None:
    from matplotlib.patches import Polygon

    d = estimated_wheelbase(robot)
    if d is None:
        return
    half = 0.5 * _BODY_WIDTH * d
    for k in np.linspace(0, robot.time.size - 1, FOOTPRINTS).round().astype(int):
        c, s = np.cos(robot.theta[k]), np.sin(robot.theta[k])
        # Body frame corners, from the front point back to the rear axle.
        corners = np.array([(0.0, half), (-d, half), (-d, -half), (0.0, -half)])
        world = np.column_stack((robot.x[k] + c * corners[:, 0] - s * corners[:, 1],
                                 robot.y[k] + s * corners[:, 0] + c * corners[:, 1]))
        axes.add_patch(Polygon(world, closed=True, fill=False, edgecolor=colour, alpha=0.6))


def _obstacles(axes: Axes, run: RunData) -> None:
    """The scenario's obstacles, filled grey."""
    from matplotlib.patches import Circle, Polygon

    obstacles = () if run.scenario is None else run.scenario.formation.obstacles
    for k, obstacle in enumerate(obstacles):
        label = "obstacle" if k == 0 else None
        if isinstance(obstacle, CircleObstacle):
            axes.add_patch(Circle((obstacle.x, obstacle.y), obstacle.radius, color="0.6",
                                  label=label))
        else:
            axes.add_patch(Polygon(obstacle.vertices, closed=True, color="0.6", label=label))


def _draw_trajectories(axes: Axes, run: RunData) -> None:
    _obstacles(axes, run)
    colours = _colours(run)
    for name, robot in run.robots.items():
        colour = colours[name]
        axes.plot(robot.x, robot.y, color=colour, linewidth=1.2, label=_label(run, name))
        axes.plot(robot.x[0], robot.y[0], "o", color=colour)
        axes.plot(robot.x[-1], robot.y[-1], "s", color=colour)
        _footprints(axes, robot, colour)
    axes.plot([], [], "o", color="0.4", linestyle="none", label="start")
    axes.plot([], [], "s", color="0.4", linestyle="none", label="end")
    axes.set_aspect("equal", adjustable="datalim")
    _legend(axes)


def trajectories_figure(run: RunData) -> Figure:
    """Figure 4a: every robot's front-point path (m), car footprints at ``FOOTPRINTS``
    evenly spaced samples, start and end marked, and the scenario's obstacles."""
    figure, axes = _single("Trajectories of the front points", "x (m)", "y (m)")
    _draw_trajectories(axes, run)
    return figure


def _event_lines(axes: Axes, run: RunData) -> None:
    """A vertical line at each event of the scenario the bag carries, named by its kind."""
    scenario = run.scenario
    if scenario is None:
        return
    for k, event in enumerate(scenario.events):
        t = event.step * scenario.timing.dt
        axes.axvline(t, color="0.35", linestyle=(0, (4, 2)), linewidth=0.9,
                     gid=f"{EVENT_GID}:{event.kind.value}",
                     label="events" if k == 0 else "_nolegend_")
        axes.annotate(event.kind.value, (t, 1.0), xycoords=("data", "axes fraction"),
                      xytext=(2, -2), textcoords="offset points", va="top",
                      fontsize="x-small", color="0.35")


def velocities_figure(run: RunData) -> Figure:
    """Figure 4b: the front-point speed V (m/s) of the leader (dashed) and the followers."""
    figure, axes = _single("Front-point speeds", "time (s)", "speed V (m/s)")
    colours = _colours(run)
    leader = run.robots[run.leader]
    axes.plot(leader.time, leader.speed, color=colours[run.leader], linestyle="--",
              linewidth=1.0, label=_label(run, run.leader))
    for name in run.followers:
        robot = run.robots[name]
        axes.plot(robot.time, robot.speed, color=colours[name], label=name)
    _event_lines(axes, run)
    _legend(axes)
    return figure


def position_error_figure(run: RunData, threshold: float = DEFAULT_THRESHOLD) -> Figure:
    """Figure 4c: each follower's position error (m), with the convergence ``threshold`` (m)."""
    figure, axes = _single("Position error", "time (s)", "position error (m)")
    colours = _colours(run)
    for name, series in run.followers.items():
        axes.plot(series.time, series.position_error, color=colours[name], label=name)
    axes.axhline(threshold, color="0.5", linestyle="--", linewidth=1.0,
                 label=f"threshold {threshold:g} m")
    _event_lines(axes, run)
    _legend(axes)
    return figure


def heading_error_figure(run: RunData) -> Figure:
    """Figure 4d: each follower's heading error (deg)."""
    figure, axes = _single("Heading error", "time (s)", "heading error (deg)")
    colours = _colours(run)
    for name, series in run.followers.items():
        axes.plot(series.time, np.rad2deg(series.heading_error), color=colours[name],
                  label=name)
    _event_lines(axes, run)
    _legend(axes)
    return figure


def _limit_lines(axes: Axes, run: RunData) -> None:
    """The steering limits and, for conventional cars, the jam angles the scenario states:
    one pair of lines per distinct angle (deg)."""
    scenario = run.scenario
    if scenario is None:
        return
    robots = [(scenario.formation.leader.name, scenario.formation.leader.robot)] + [
        (f.name, f.robot) for f in scenario.formation.followers]
    limits: dict[tuple[str, float], list[str]] = {}
    for name, robot in robots:
        limits.setdefault((STEER_LIMIT_GID, robot.limits.max_steer), []).append(name)
        if robot.model is ModelKind.CONVENTIONAL:
            limits.setdefault((JAM_ANGLE_GID, robot.limits.jam_angle), []).append(name)
    for (gid, angle), names in limits.items():
        steer = gid == STEER_LIMIT_GID
        degrees = math.degrees(angle)
        who = "" if steer and len(names) == len(robots) else f" ({', '.join(names)})"
        what = "steering limit" if steer else "jam angle"
        for sign in (1.0, -1.0):
            axes.axhline(sign * degrees, color="0.5", linestyle=":" if steer else "-.",
                         linewidth=1.0, gid=gid,
                         label=f"{what} ±{degrees:.4g}°{who}" if sign > 0 else "_nolegend_")


def _draw_steering(axes: Axes, run: RunData) -> None:
    colours = _colours(run)
    for name, robot in run.robots.items():
        leader = name == run.leader
        axes.plot(robot.time, np.rad2deg(robot.phi), color=colours[name],
                  linestyle="--" if leader else "-", linewidth=1.0 if leader else 1.2,
                  label=_label(run, name))
    for sign in (1.0, -1.0):
        axes.axhline(sign * 90.0, color="tab:red", linestyle="--", linewidth=1.0,
                     gid=RIGHT_ANGLE_GID, label="±90°" if sign > 0 else "_nolegend_")
    _limit_lines(axes, run)
    _event_lines(axes, run)
    for name, series in run.followers.items():
        colour = colours[name]
        for k, (start, end) in enumerate(held_intervals(series.time, series.saturated)):
            axes.axvspan(start, end, color=colour, alpha=0.15, linewidth=0,
                         gid=f"{SATURATED_GID}:{name}",
                         label=f"{name} saturated" if k == 0 else "_nolegend_")
        for k, t in enumerate(increase_times(series.time, series.frame_switches)):
            axes.axvline(float(t), color=colour, linestyle=":", linewidth=0.8,
                         gid=f"{FRAME_SWITCH_GID}:{name}",
                         label=f"{name} frame switch" if k == 0 else "_nolegend_")
    for name, robot in run.robots.items():
        jams = increase_times(robot.car.time, robot.car.jam_events)
        if jams.size:
            axes.plot(jams, np.rad2deg(np.interp(jams, robot.time, robot.phi)), "X",
                      color=colours[name], markersize=8, linestyle="none",
                      gid=f"{JAM_GID}:{name}", label=f"{name} jam")
    axes.set_ylim(-105.0, 105.0)
    axes.set_yticks(np.arange(-90.0, 91.0, 30.0))
    # Below the axes: inside, it would hide the ±90° lines, the part that matters most.
    axes.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize="x-small", ncols=3)


def steering_figure(run: RunData) -> Figure:
    """Every robot's steering angle phi (deg) against time (s), with the ±90° lines, the
    scenario's steering limits and jam angles (when the bag carries the scenario), each
    follower's saturated intervals shaded, its frame switches (the rotated chain frame of
    docs/math.md) as vertical lines, and each car's jams (conventional model) marked."""
    figure, axes = _single("Steering angles", "time (s)", "steering angle phi (deg)")
    _draw_steering(axes, run)
    return figure


def write_figure4(run: RunData, out_dir: Path, *,
                  threshold: float = DEFAULT_THRESHOLD) -> list[Path]:
    """Write the four panels of Figure 4 into ``out_dir`` (created) and return their paths.

    ``threshold`` (m) is the convergence threshold drawn on the position-error panel.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        save_figure(trajectories_figure(run), out_dir / TRAJECTORIES),
        save_figure(velocities_figure(run), out_dir / VELOCITIES),
        save_figure(position_error_figure(run, threshold), out_dir / POSITION_ERROR),
        save_figure(heading_error_figure(run), out_dir / HEADING_ERROR),
    ]


def write_steering(run: RunData, out_dir: Path) -> Path:
    """Write :func:`steering_figure` into ``out_dir`` (created) as ``STEERING``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return save_figure(steering_figure(run), out_dir / STEERING)


RUN_FIGURES = (TRAJECTORIES, VELOCITIES, POSITION_ERROR, HEADING_ERROR, STEERING)
"""The PNGs every run writes, in the order :func:`write_run_figures` returns them."""


def run_figure(name: str, run: RunData, threshold: float = DEFAULT_THRESHOLD) -> Figure:
    """The panel of :data:`RUN_FIGURES` written as ``name``."""
    if name == POSITION_ERROR:
        return position_error_figure(run, threshold)
    draw: dict[str, Callable[[RunData], Figure]] = {
        TRAJECTORIES: trajectories_figure, VELOCITIES: velocities_figure,
        HEADING_ERROR: heading_error_figure, STEERING: steering_figure}
    return draw[name](run)


def _write_one(job: tuple[str, RunData, Path, float]) -> Path:
    name, run, out_dir, threshold = job
    return save_figure(run_figure(name, run, threshold), out_dir / name)


def _import_backend() -> None:
    import matplotlib.backends.backend_agg  # noqa: F401


def forkable() -> bool:
    """Whether this process may fork workers: fork exists and no other thread runs (one could
    hold a lock the child would then wait on forever)."""
    return threading.active_count() == 1 and "fork" in multiprocessing.get_all_start_methods()


def figure_jobs() -> int:
    """Processes to draw a run's figures in: one per core this process may use, at most one
    per figure (benchmarks/bench_figures.py measures them against one after the other)."""
    return max(1, min(len(RUN_FIGURES), len(os.sched_getaffinity(0))))


class FigureWorkers:
    """Where a run's figures are drawn: in ``jobs`` processes forked when this is made, where
    fork is safe, else in this one (the same bytes either way). Made before a bag is read, the
    workers import matplotlib while this process reads it; each job then carries its run
    (pickled: about 2 MB for the default scenario's, a millisecond). A context manager."""

    def __init__(self, jobs: int = 1) -> None:
        self._pool = (multiprocessing.get_context("fork").Pool(jobs, _import_backend)
                      if jobs > 1 and forkable() else None)

    def write_run(self, run: RunData, out_dir: Path, *,
                  threshold: float = DEFAULT_THRESHOLD) -> list[Path]:
        """Write :data:`RUN_FIGURES` into ``out_dir`` (created) and return their paths."""
        out_dir.mkdir(parents=True, exist_ok=True)
        jobs = [(name, run, out_dir, threshold) for name in RUN_FIGURES]
        if self._pool is None:
            return [_write_one(job) for job in jobs]
        return self._pool.map(_write_one, jobs, chunksize=1)

    def close(self) -> None:
        """Stop the workers (idempotent)."""
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None

    def __enter__(self) -> FigureWorkers:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


def write_run_figures(run: RunData, out_dir: Path, *, threshold: float = DEFAULT_THRESHOLD,
                      jobs: int = 1) -> list[Path]:
    """Write :data:`RUN_FIGURES` into ``out_dir`` (created) and return their paths; with
    ``jobs`` > 1 drawn in that many forked processes (:class:`FigureWorkers`)."""
    with FigureWorkers(jobs) as workers:
        return workers.write_run(run, out_dir, threshold=threshold)


def _grid(count: int) -> tuple[int, int]:
    columns = min(count, 2)
    return math.ceil(count / columns), columns


def comparison_trajectories_figure(runs: Labelled) -> Figure:
    """Each run's trajectories (as :func:`trajectories_figure`) in its own subplot."""
    figure, grid = _figure(*_grid(len(runs)))
    for axes, (label, run) in zip(grid, runs, strict=False):
        _dress(axes, label, "x (m)", "y (m)")
        _draw_trajectories(axes, run)
    for axes in grid[len(runs):]:
        axes.set_visible(False)
    figure.suptitle("Trajectories of the front points")
    return figure


def _compare_errors(runs: Labelled, title: str, ylabel: str, heading: bool) -> Figure:
    figure, axes = _single(title, "time (s)", ylabel)
    for i, (label, run) in enumerate(runs):
        for style, (name, series) in zip(itertools.cycle(_FOLLOWER_STYLES),
                                         run.followers.items(), strict=False):
            error = np.rad2deg(series.heading_error) if heading else series.position_error
            axes.plot(series.time, error, color=f"C{i}", linestyle=style,
                      label=f"{label}: {name}")
    if not heading:
        for threshold in sorted({convergence_threshold(run) for _, run in runs}):
            axes.axhline(threshold, color="0.5", linestyle="--", linewidth=1.0,
                         label=f"threshold {threshold:g} m")
    _legend(axes)
    return figure


def comparison_position_error_figure(runs: Labelled) -> Figure:
    """Every follower's position error (m) of every run on shared axes: a colour per run, a
    line style per follower, and each run's convergence threshold."""
    return _compare_errors(runs, "Position error", "position error (m)", heading=False)


def comparison_heading_error_figure(runs: Labelled) -> Figure:
    """Every follower's heading error (deg) of every run on shared axes."""
    return _compare_errors(runs, "Heading error", "heading error (deg)", heading=True)


def comparison_steering_figure(runs: Labelled) -> Figure:
    """Each run's steering panel (as :func:`steering_figure`) in its own row, on a shared
    time axis."""
    figure, grid = _figure(len(runs), sharex=True)
    for i, (axes, (label, run)) in enumerate(zip(grid, runs, strict=True)):
        _dress(axes, label, "time (s)" if i == len(runs) - 1 else "", "phi (deg)")
        _draw_steering(axes, run)
    figure.suptitle("Steering angles")
    return figure


def write_comparison(runs: Labelled, out_dir: Path) -> list[Path]:
    """Write the side-by-side figures of ``runs`` into ``out_dir`` (created): trajectories,
    position error, heading error, steering; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        save_figure(comparison_trajectories_figure(runs), out_dir / COMPARE_TRAJECTORIES),
        save_figure(comparison_position_error_figure(runs), out_dir / COMPARE_POSITION_ERROR),
        save_figure(comparison_heading_error_figure(runs), out_dir / COMPARE_HEADING_ERROR),
        save_figure(comparison_steering_figure(runs), out_dir / COMPARE_STEERING),
    ]
