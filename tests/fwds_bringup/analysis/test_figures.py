"""Figures from a short run read back from its bag: Figure 4's four PNG panels, the steering
panel (inspected through the Figure it draws, not its pixels), and the side-by-side figures."""

from __future__ import annotations

import dataclasses
import multiprocessing
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from fwds_bringup.analysis import figures
from fwds_bringup.analysis.figures import (
    comparison_position_error_figure,
    comparison_steering_figure,
    comparison_trajectories_figure,
    estimated_wheelbase,
    steering_figure,
    write_comparison,
    write_figure4,
    write_run_figures,
    write_steering,
)
from fwds_bringup.analysis.pipeline import write_all
from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.analysis.series import RunData
from fwds_bringup.bag.batch_writer import write_sim_bag
from fwds_bringup.scenario.scenario import parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.batch import InitialState, Timing, simulate
from fwds_kinematics.state import Posture
from tests.support.bringup_support import mixed_formation

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> RunData:
    """A leader on a circle, an FWDS follower f1 (wheelbase 0.5 m) and a conventional one f2
    (0.4 m, which jams turning round to face the leader), 3 s; no scenario in the bag."""
    formation = mixed_formation()
    initial = InitialState(Posture.of(0.0, 0.0, 3.0, np.arcsin(0.05)), (
        Posture.of(-1.5, 0.5, np.deg2rad(-15.0), np.deg2rad(45.0)),
        Posture.of(-0.5, -0.5, np.deg2rad(-15.0), np.deg2rad(-45.0))))
    result = simulate(formation, initial, Timing(0.01, 3.0))
    bag = tmp_path_factory.mktemp("figures") / "bag"
    write_sim_bag(result, formation, "figures", "", bag)
    return read_run(bag)


def _axes(figure: Figure) -> Axes:
    (axes,) = figure.axes
    return axes


def _lines(axes: Axes, gid: str) -> list[Line2D]:
    return [line for line in axes.get_lines() if line.get_gid() == gid]


def _spans(axes: Axes, gid: str) -> list[tuple[float, float]]:
    return sorted((patch.get_x(), patch.get_x() + patch.get_width()) for patch in axes.patches
                  if isinstance(patch, Rectangle) and patch.get_gid() == gid)


def _x(line: Line2D) -> FloatArray:
    return np.asarray(line.get_xdata(), dtype=np.float64)


def _y(line: Line2D) -> FloatArray:
    return np.asarray(line.get_ydata(), dtype=np.float64)


def _levels(lines: list[Line2D]) -> list[float]:
    """The heights of horizontal lines (each line's y is the same at both ends)."""
    levels = []
    for line in lines:
        y = _y(line)
        assert y.min() == y.max()
        levels.append(float(y[0]))
    return sorted(levels)


def test_figure4_writes_four_non_empty_png_panels(run: RunData, tmp_path: Path) -> None:
    paths = write_figure4(run, tmp_path / "out")
    assert [p.name for p in paths] == ["fig4a_trajectories.png", "fig4b_velocities.png",
                                       "fig4c_position_error.png", "fig4d_heading_error.png"]
    for path in paths:
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE), path
        assert len(data) > 10_000, path  # a drawn panel, not an empty canvas


def test_the_footprints_use_each_cars_wheelbase_recovered_from_odometry(run: RunData) -> None:
    wheelbases = {name: estimated_wheelbase(robot) for name, robot in run.robots.items()}
    assert wheelbases == {"leader": pytest.approx(0.5), "f1": pytest.approx(0.5),
                          "f2": pytest.approx(0.4)}


def test_the_steering_panel_is_written_as_a_png(run: RunData, tmp_path: Path) -> None:
    path = write_steering(run, tmp_path / "out")
    assert path == tmp_path / "out" / "fig_steering.png"
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    assert len(data) > 10_000


def test_the_steering_panel_draws_dashed_lines_at_plus_and_minus_90_degrees(
        run: RunData) -> None:
    lines = _lines(_axes(steering_figure(run)), figures.RIGHT_ANGLE_GID)
    assert _levels(lines) == [-90.0, 90.0]
    assert {line.get_linestyle() for line in lines} == {"--"}


def test_the_steering_panel_plots_every_robots_steering_angle_in_degrees(
        run: RunData) -> None:
    by_label = {str(line.get_label()): line for line in _axes(steering_figure(run)).get_lines()}
    for name, robot in run.robots.items():
        line = by_label[name]  # (a leader's name with "leader" in it is not annotated)
        np.testing.assert_array_equal(_x(line), robot.time)
        np.testing.assert_allclose(_y(line), np.rad2deg(robot.phi), rtol=0, atol=1e-12)


def test_the_steering_panel_shades_saturation_and_marks_frame_switches_at_their_times(
        run: RunData) -> None:
    series = run.followers["f1"]
    t = series.time
    saturated = np.zeros(t.size, dtype=np.bool_)
    saturated[10:20] = saturated[50:60] = True
    switches = np.zeros(t.size, dtype=np.int64)
    switches[100:] = 1
    switches[200:] = 3  # two switches within one sample: one line
    edited = dataclasses.replace(run, followers={**run.followers, "f1": dataclasses.replace(
        series, saturated=saturated, frame_switches=switches)})
    axes = _axes(steering_figure(edited))
    assert _spans(axes, "saturated:f1") == [(t[10], t[20]), (t[50], t[60])]
    marks = _lines(axes, "frame-switch:f1")
    assert sorted(float(_x(line)[0]) for line in marks) == [t[100], t[200]]


def test_a_run_without_saturation_or_switches_has_no_such_marks(run: RunData) -> None:
    series = run.followers["f1"]
    calm = dataclasses.replace(run, followers={**run.followers, "f1": dataclasses.replace(
        series, saturated=np.zeros_like(series.saturated),
        frame_switches=np.zeros_like(series.frame_switches))})
    axes = _axes(steering_figure(calm))
    assert _spans(axes, "saturated:f1") == []
    assert _lines(axes, "frame-switch:f1") == []


def test_the_steering_panel_marks_each_jam_of_the_conventional_car(run: RunData) -> None:
    car = run.robots["f2"].car
    onsets = [float(car.time[k]) for k in range(1, car.time.size)
              if car.jam_events[k] > car.jam_events[k - 1]]
    assert onsets  # the conventional follower jams in this run
    axes = _axes(steering_figure(run))
    (marks,) = _lines(axes, "jam:f2")
    np.testing.assert_array_equal(_x(marks), onsets)
    assert _lines(axes, "jam:f1") == []  # the FWDS car cannot jam


def test_the_steering_panel_draws_the_scenarios_steering_limit_and_jam_angle(
        run: RunData) -> None:
    assert _lines(_axes(steering_figure(run)), figures.STEER_LIMIT_GID) == []  # no scenario
    # jamming_comparison: max_steer 89 deg for all, jam_angle 85 deg for its conventional car.
    with_scenario = dataclasses.replace(
        run, scenario_yaml=resolve("jamming_comparison").read_text())
    axes = _axes(steering_figure(with_scenario))
    assert _levels(_lines(axes, figures.STEER_LIMIT_GID)) == pytest.approx([-89.0, 89.0])
    assert _levels(_lines(axes, figures.JAM_ANGLE_GID)) == pytest.approx([-85.0, 85.0])


def test_the_position_error_comparison_draws_every_follower_of_every_run(run: RunData) -> None:
    axes = _axes(comparison_position_error_figure([("first", run), ("second", run)]))
    by_label = {str(line.get_label()): line for line in axes.get_lines()}
    for label in ("first", "second"):
        for name, series in run.followers.items():
            line = by_label[f"{label}: {name}"]
            np.testing.assert_array_equal(_y(line), series.position_error)
    # One colour per run.
    assert by_label["first: f1"].get_color() == by_label["first: f2"].get_color()
    assert by_label["first: f1"].get_color() != by_label["second: f1"].get_color()


def test_the_trajectory_and_steering_comparisons_give_each_run_its_own_axes(
        run: RunData) -> None:
    runs = [("a", run), ("b", run), ("c", run)]
    visible = [axes for axes in comparison_trajectories_figure(runs).axes if axes.get_visible()]
    assert [axes.get_title() for axes in visible] == ["a", "b", "c"]
    rows = comparison_steering_figure(runs).axes
    assert [axes.get_title() for axes in rows] == ["a", "b", "c"]
    for axes in rows:
        assert _levels(_lines(axes, figures.RIGHT_ANGLE_GID)) == [-90.0, 90.0]


def test_the_comparison_is_written_as_four_pngs(run: RunData, tmp_path: Path) -> None:
    paths = write_comparison([("a", run), ("b", run)], tmp_path)
    assert [p.name for p in paths] == ["compare_trajectories.png", "compare_position_error.png",
                                       "compare_heading_error.png", "compare_steering.png"]
    for path in paths:
        assert path.read_bytes().startswith(PNG_SIGNATURE)


@pytest.mark.slow  # ten PNGs, for a path runs do not take by default
def test_the_runs_pngs_drawn_in_forked_processes_are_the_bytes_drawn_in_one(
        run: RunData, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Outside xdist, pytest-rerunfailures runs a server thread, which would prevent the fork.
    monkeypatch.setattr(figures, "forkable", lambda: True)
    serial = write_run_figures(run, tmp_path / "serial", threshold=0.1, jobs=1)
    forked = write_run_figures(run, tmp_path / "forked", threshold=0.1, jobs=2)
    assert [p.name for p in forked] == list(figures.RUN_FIGURES)
    assert [p.read_bytes() for p in forked] == [p.read_bytes() for p in serial]


@pytest.mark.slow  # five PNGs, for a path runs do not take by default
def test_with_another_thread_running_the_runs_pngs_are_drawn_without_forking(
        run: RunData, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("forked with a thread running")

    monkeypatch.setattr(multiprocessing, "get_context", refuse)
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        paths = write_run_figures(run, tmp_path, jobs=2)
    finally:
        release.set()
        other.join()
    assert [p.name for p in paths] == list(figures.RUN_FIGURES)
    assert all(p.read_bytes().startswith(PNG_SIGNATURE) for p in paths)


def test_the_time_panels_mark_each_event_of_the_scenario_and_none_without(
        run: RunData, tmp_path: Path) -> None:
    document = yaml.safe_load(resolve("reshape").read_text(encoding="utf-8"))
    document["timing"]["duration"] = 12.0
    document["events"] = document["events"][:1]
    scenario = parse_scenario(yaml.safe_dump(document), "reshape (12 s)")
    write_all(scenario, simulate(scenario.formation, scenario.initial, scenario.timing),
              tmp_path, figures=False)
    reshaped = read_run(tmp_path / "bag")
    for draw in (figures.velocities_figure, figures.heading_error_figure,
                 figures.position_error_figure, figures.steering_figure):
        (axes,) = draw(reshaped).axes
        lines = _lines(axes, f"{figures.EVENT_GID}:shape")
        assert [float(np.asarray(line.get_xdata())[0]) for line in lines] == [10.0], draw.__name__
        (bare,) = draw(run).axes
        assert not [line for line in bare.get_lines()
                    if str(line.get_gid()).startswith(figures.EVENT_GID)]
