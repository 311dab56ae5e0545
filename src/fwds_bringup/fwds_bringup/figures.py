"""The paper's Figure 4 from a run, as four PNGs: trajectories, speeds, position and heading
errors.

Drawn with matplotlib's object API on the Agg canvas: no pyplot, so no global figure state
and nothing to close; each figure is freed with its last reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from fwds_bringup.metrics import DEFAULT_THRESHOLD
from fwds_bringup.run_data import RobotSeries, RunData

TRAJECTORIES = "fig4a_trajectories.png"
VELOCITIES = "fig4b_velocities.png"
POSITION_ERROR = "fig4c_position_error.png"
HEADING_ERROR = "fig4d_heading_error.png"

FOOTPRINTS = 5
"""Car footprints drawn along each trajectory, evenly spaced in samples (start and end)."""
_BODY_WIDTH = 0.3
"""Footprint width as a fraction of the wheelbase."""
_DPI = 150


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


def _label(run: RunData, name: str) -> str:
    return name if name != run.leader or "leader" in name else f"{name} (leader)"


def _colours(run: RunData) -> dict[str, str]:
    """The leader in black, the followers in matplotlib's default cycle, in every panel."""
    followers = [name for name in run.robots if name != run.leader]
    return {run.leader: "k", **{name: f"C{i}" for i, name in enumerate(followers)}}


def _new_axes(title: str, xlabel: str, ylabel: str) -> tuple[Figure, Axes]:
    figure = Figure(figsize=(6.4, 4.8), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    axes.set_title(title)
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    axes.grid(True, alpha=0.3)
    return figure, axes


def _save(figure: Figure, axes: Axes, path: Path) -> Path:
    axes.legend(loc="best", fontsize="small")
    figure.savefig(path, dpi=_DPI)
    return path


def _footprints(axes: Axes, robot: RobotSeries, colour: str) -> None:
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


def _trajectories(run: RunData, colours: dict[str, str], path: Path) -> Path:
    figure, axes = _new_axes("Trajectories of the front points", "x (m)", "y (m)")
    for name, robot in run.robots.items():
        colour = colours[name]
        axes.plot(robot.x, robot.y, color=colour, linewidth=1.2, label=_label(run, name))
        axes.plot(robot.x[0], robot.y[0], "o", color=colour)
        axes.plot(robot.x[-1], robot.y[-1], "s", color=colour)
        _footprints(axes, robot, colour)
    axes.plot([], [], "o", color="0.4", linestyle="none", label="start")
    axes.plot([], [], "s", color="0.4", linestyle="none", label="end")
    axes.set_aspect("equal", adjustable="datalim")
    return _save(figure, axes, path)


def _velocities(run: RunData, colours: dict[str, str], path: Path) -> Path:
    figure, axes = _new_axes("Front-point speeds", "time (s)", "speed V (m/s)")
    leader = run.robots[run.leader]
    axes.plot(leader.time, leader.speed, color=colours[run.leader], linestyle="--",
              linewidth=1.0, label=_label(run, run.leader))
    for name in run.followers:
        robot = run.robots[name]
        axes.plot(robot.time, robot.speed, color=colours[name], label=name)
    return _save(figure, axes, path)


def _position_error(run: RunData, colours: dict[str, str], threshold: float,
                    path: Path) -> Path:
    figure, axes = _new_axes("Position error", "time (s)", "position error (m)")
    for name, series in run.followers.items():
        axes.plot(series.time, series.position_error, color=colours[name], label=name)
    axes.axhline(threshold, color="0.5", linestyle="--", linewidth=1.0,
                 label=f"threshold {threshold:g} m")
    return _save(figure, axes, path)


def _heading_error(run: RunData, colours: dict[str, str], path: Path) -> Path:
    figure, axes = _new_axes("Heading error", "time (s)", "heading error (deg)")
    for name, series in run.followers.items():
        axes.plot(series.time, np.rad2deg(series.heading_error), color=colours[name],
                  label=name)
    return _save(figure, axes, path)


def write_figure4(run: RunData, out_dir: Path, *,
                  threshold: float = DEFAULT_THRESHOLD) -> list[Path]:
    """Write the four panels of Figure 4 into ``out_dir`` (created) and return their paths.

    ``threshold`` (m) is the convergence threshold drawn on the position-error panel.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    colours = _colours(run)
    return [
        _trajectories(run, colours, out_dir / TRAJECTORIES),
        _velocities(run, colours, out_dir / VELOCITIES),
        _position_error(run, colours, threshold, out_dir / POSITION_ERROR),
        _heading_error(run, colours, out_dir / HEADING_ERROR),
    ]
