"""What the reproduction's runs show, as plain data: a pure function of the runs.

:func:`summarise` turns the runs of :func:`fwds_bringup.reproduction.runner.plan` (each read back
from its bag) into :class:`Findings`: per controller and follower how the paper's simulation
and experiment went, Table 1 beside our experiment run, circle fits of the table and of our
leader, and the jamming comparison. Every number the document states comes from here or from
:mod:`fwds_bringup.reproduction.paper_data`.
Lengths in m, times in s, angles in degrees unless named rad.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from fwds_bringup.analysis.metrics import driving_stuck, first_time
from fwds_bringup.analysis.metrics_model import Metrics
from fwds_bringup.analysis.series import RobotSeries, RunData
from fwds_bringup.reproduction.paper_data import (
    STATED_EXPERIMENT_NU,
    STATED_EXPERIMENT_OMEGA,
    TABLE1,
    TABLE1_FOLLOWERS,
    Point,
    TableRow,
)
from fwds_bringup.scenario.scenario import Scenario, gains_of
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.leader import ConstantInputs

_N = TypeVar("_N", int, float)

SIMULATION = "paper_simulation"
EXPERIMENT = "paper_experiment"
JAMMING = "jamming_comparison"


@dataclass(frozen=True)
class RunSpec:
    """One run of the document: a shipped scenario, the law every follower runs at default
    gains (None: as the scenario file states) and a run length (s) shorter than the
    scenario's (None: the scenario's own)."""

    scenario: str
    controller: ControllerName | None
    duration: float | None


@dataclass(frozen=True)
class Run:
    """A run as read back from its bag: the scenario as run, the data and its metrics
    (:mod:`fwds_bringup.analysis.metrics`)."""

    spec: RunSpec
    scenario: Scenario
    data: RunData
    metrics: Metrics


@dataclass(frozen=True)
class ControllerRow:
    """How one follower did under one controller: the law, whether the scenario file states
    it, its gains, the run's length, convergence (time, final and RMS position error), when
    the error first came under the threshold, the first blow-up and divergence (None: none)."""

    controller: str
    as_stated: bool
    gains: tuple[tuple[str, float], ...]
    duration: float
    follower: str
    converged: bool
    convergence_time: float | None
    final_error: float | None
    rms_error: float | None
    first_within: float | None
    blow_up_time: float | None
    diverged_time: float | None


@dataclass(frozen=True)
class BlowUp:
    """The printed law's first blow-up on a follower: when, and the direction of travel of the
    front point there, ``psi = theta + phi`` (deg), of the follower and of its target."""

    follower: str
    time: float
    psi: float
    target_psi: float


@dataclass(frozen=True)
class SpiralFacts:
    """The paper's simulation as stated: the leader's steering angle at the start and the end
    (deg), its front point's turning radius ``d / |sin phi|`` at the end (m), when its
    direction of travel first reaches ±90° (s, None: never) and the printed law's blow-ups."""

    leader_phi_start: float
    leader_phi_end: float
    leader_radius_end: float
    leader_psi_90_time: float | None
    blow_ups: tuple[BlowUp, ...]


@dataclass(frozen=True)
class CircleFit:
    """A least-squares circle through timed positions: centre (m), radius (m), the largest
    distance (m) of a position from it, the time of a lap (s) from the mean angular rate, the
    speed along it (m/s), and the turning sense."""

    centre: Point
    radius: float
    max_residual: float
    lap_time: float
    speed: float
    clockwise: bool


@dataclass(frozen=True)
class StatedInputs:
    """What the experiment's stated leader inputs would give: at ``nu`` (m/s) a lap of the
    table's circle would take ``lap_time_at_nu`` (s); read as a yaw rate, ``omega`` (rad/s)
    gives a circle of radius ``nu / omega`` (m) and a lap of ``2 pi / omega`` (s)."""

    nu: float
    omega: float
    lap_time_at_nu: float
    radius_nu_over_omega: float
    lap_time_at_omega: float


@dataclass(frozen=True)
class Table1Line:
    """One Table 1 row beside ours at the same time, and each robot's distance (m) from the
    table's position."""

    paper: TableRow
    ours: TableRow
    leader_diff: float
    follower1_diff: float
    follower2_diff: float


@dataclass(frozen=True)
class Table1Summary:
    """Over the rows: the leader's largest and RMS difference, each follower's largest (m)."""

    leader_max: float
    leader_rms: float
    follower1_max: float
    follower2_max: float


@dataclass(frozen=True)
class Spacing:
    """A Table 1 follower's distance from the leader over the rows (m): least, mean, largest;
    and the slot distance the scenario gives it."""

    follower: str
    least: float
    mean: float
    largest: float
    slot: float


@dataclass(frozen=True)
class StartHeading:
    """A follower's heading and its target's at the start (deg, wrapped to (-180°, 180°])."""

    follower: str
    heading: float
    target_heading: float


@dataclass(frozen=True)
class ExperimentFacts:
    """Table 1 against the experiment run as stated, the table's leader-follower spacing, the
    circle fits, the stated inputs, our leader's constant inputs (nu m/s, phi deg), where its
    front point heads at the start (deg) and the followers' start headings."""

    lines: tuple[Table1Line, ...]
    summary: Table1Summary
    spacing: tuple[Spacing, ...]
    start_headings: tuple[StartHeading, ...]
    table_circle: CircleFit
    our_circle: CircleFit
    stated: StatedInputs
    leader_nu: float
    leader_phi: float
    leader_psi_start: float


@dataclass(frozen=True)
class JamRow:
    """One follower of the jamming comparison: its car model, jam angle (deg), jam events,
    time jammed (s), first jam (s, None: none), largest |phi| (deg), largest |yaw rate|
    (rad/s) and convergence time (s, None: did not converge)."""

    follower: str
    model: str
    jam_angle: float
    jam_events: int
    jammed_time: float
    first_jam: float | None
    max_abs_phi: float
    max_abs_yaw_rate: float
    convergence_time: float | None


@dataclass(frozen=True)
class Figures:
    """The document's figures, as paths relative to DOCS_DIR: the simulation's errors under
    every law, the Figure 4 panels (and steering) of a simulation run and of the experiment,
    Table 1 over the experiment, and the jamming comparison's steering and yaw rate."""

    simulation_errors: str
    simulation_panels: tuple[str, ...]
    experiment_panels: tuple[str, ...]
    table1: str
    jamming_steering: str
    jamming_yaw: str

    def all(self) -> tuple[str, ...]:
        """Every figure, in the order the document shows them."""
        return (self.simulation_errors, *self.simulation_panels, self.table1,
                *self.experiment_panels, self.jamming_steering, self.jamming_yaw)


@dataclass(frozen=True)
class Findings:
    """Everything the document states."""

    versions: tuple[tuple[str, str], ...]
    scenarios: Mapping[str, Scenario]
    """The three scenarios as their files state them."""
    simulation: tuple[ControllerRow, ...]
    experiment_rows: tuple[ControllerRow, ...]
    spiral: SpiralFacts
    experiment: ExperimentFacts
    jamming: tuple[JamRow, ...]
    figure4_run: str
    """The law whose run of the simulation Figure 4 shows."""
    figures: Figures


def figure_paths(folder: str, panels: tuple[str, ...], steering: str) -> Figures:
    """The figure paths under ``folder`` (relative to DOCS_DIR), given the file names of the
    Figure 4 ``panels`` and of the ``steering`` panel."""
    return Figures(
        simulation_errors=f"{folder}/{SIMULATION}_position_errors.png",
        simulation_panels=tuple(f"{folder}/{SIMULATION}/{n}" for n in (*panels, steering)),
        experiment_panels=tuple(f"{folder}/{EXPERIMENT}/{n}" for n in (*panels, steering)),
        table1=f"{folder}/table1.png",
        jamming_steering=f"{folder}/{JAMMING}/{steering}",
        jamming_yaw=f"{folder}/{JAMMING}_yaw_rate.png",
    )


def runs_of(runs: Mapping[RunSpec, Run], scenario: str) -> tuple[Run, ...]:
    """The runs of one scenario, as stated first."""
    chosen = [run for spec, run in runs.items() if spec.scenario == scenario]
    return tuple(sorted(chosen, key=lambda run: run.spec.controller is not None))


def as_stated(runs: Mapping[RunSpec, Run], scenario: str) -> Run:
    """The run of ``scenario`` as its file states it."""
    return runs_of(runs, scenario)[0]


def law_run(runs: Mapping[RunSpec, Run], scenario: str, name: ControllerName) -> Run:
    """The run of ``scenario`` on the law ``name`` (as stated if the file states it)."""
    return next(run for run in runs_of(runs, scenario) if controller_of(run.scenario).name is name)


def controller_of(scenario: Scenario) -> ControllerSpec:
    """The controller of a scenario's first follower (every follower's, in these scenarios)."""
    return scenario.formation.followers[0].controller


def controller_rows(run: Run) -> tuple[ControllerRow, ...]:
    """One row per follower of ``run``, from its metrics."""
    spec = controller_of(run.scenario)
    gains = tuple(gains_of(spec).items())
    duration = float(run.metrics["duration_s"])
    threshold = run.scenario.convergence_threshold
    rows = []
    for name, m in run.metrics["followers"].items():
        series = run.data.followers[name]
        rows.append(ControllerRow(
            spec.name.value, run.spec.controller is None, gains, duration, name,
            bool(m["converged"]), m["convergence_time_s"], m["final_position_error_m"],
            m["rms_position_error_m"], first_time(series.time, series.position_error < threshold),
            m["first_blow_up_time_s"], m["diverged_time_s"]))
    return tuple(rows)


def _psi_deg(theta: FloatArray, phi: FloatArray) -> FloatArray:
    """The front point's direction of travel ``theta + phi``, wrapped to (-180°, 180°]."""
    psi = np.rad2deg(np.angle(np.exp(1j * (theta + phi))))
    return np.asarray(psi, dtype=np.float64)


def _wrapped_deg(angle: float) -> float:
    return float(_psi_deg(np.asarray(angle), np.asarray(0.0)))


def spiral_facts(run: Run) -> SpiralFacts:
    """The leader's spiral and the printed law's blow-ups, from the simulation as stated."""
    leader = run.data.robots[run.data.leader]
    psi = _psi_deg(leader.theta, leader.phi)
    blow_ups = []
    for name, series in run.data.followers.items():
        hits = np.flatnonzero(series.blown_up)
        if not hits.size:
            continue
        k = int(hits[0])
        robot = run.data.robots[name]
        t = float(series.time[k])
        own = float(np.interp(t, robot.time, _psi_deg(robot.theta, robot.phi)))
        target = _psi_deg(series.reference_theta[k:k + 1], series.reference_phi[k:k + 1])
        blow_ups.append(BlowUp(name, t, own, float(target[0])))
    d = run.scenario.formation.leader.robot.wheelbase
    return SpiralFacts(
        leader_phi_start=float(np.rad2deg(leader.phi[0])),
        leader_phi_end=float(np.rad2deg(leader.phi[-1])),
        leader_radius_end=float(d / abs(math.sin(leader.phi[-1]))),
        leader_psi_90_time=first_time(leader.time, np.abs(psi) >= 90.0),
        blow_ups=tuple(blow_ups),
    )


def fit_circle(time: FloatArray, x: FloatArray, y: FloatArray) -> CircleFit:
    """The algebraic least-squares circle through ``(x, y)`` (Kåsa's fit: ``x² + y²`` linear
    in the centre and ``r² - |c|²``), its angular rate fitted as a line in ``time``."""
    design = np.column_stack((x, y, np.ones_like(x)))
    (a, b, c), *_ = np.linalg.lstsq(design, x**2 + y**2, rcond=None)
    cx, cy = 0.5 * a, 0.5 * b
    radius = math.sqrt(c + cx**2 + cy**2)
    residual = float(np.max(np.abs(np.hypot(x - cx, y - cy) - radius)))
    angle = np.unwrap(np.arctan2(y - cy, x - cx))
    rate = float(np.polyfit(time, angle, 1)[0])
    return CircleFit(Point(float(cx), float(cy)), radius, residual, 2.0 * math.pi / abs(rate),
                     radius * abs(rate), rate < 0.0)


def _position(robot: RobotSeries, t: float) -> Point:
    # Exact at a sample: Table 1's times are whole multiples of the step.
    return Point(float(np.interp(t, robot.time, robot.x)), float(np.interp(t, robot.time, robot.y)))


def _distance(a: Point, b: Point) -> float:
    return math.hypot(a.x - b.x, a.y - b.y)


def table1_lines(data: RunData) -> tuple[Table1Line, ...]:
    """Table 1 beside our run at the table's times."""
    first, second = (data.robots[name] for name in TABLE1_FOLLOWERS)
    lines = []
    for row in TABLE1:
        ours = TableRow(row.time, _position(data.robots[data.leader], row.time),
                        _position(first, row.time), _position(second, row.time))
        lines.append(Table1Line(row, ours, _distance(row.leader, ours.leader),
                                _distance(row.follower1, ours.follower1),
                                _distance(row.follower2, ours.follower2)))
    return tuple(lines)


def table1_summary(lines: tuple[Table1Line, ...]) -> Table1Summary:
    """The largest and RMS differences over the rows."""
    leader = np.array([line.leader_diff for line in lines])
    return Table1Summary(float(leader.max()), float(np.sqrt(np.mean(leader**2))),
                         max(line.follower1_diff for line in lines),
                         max(line.follower2_diff for line in lines))


def table1_spacing(scenario: Scenario) -> tuple[Spacing, ...]:
    """How far each Table 1 follower is from the leader, against its slot in ``scenario``."""
    slots = {f.name: float(f.slot.distance) for f in scenario.formation.followers}
    spacing = []
    for name in TABLE1_FOLLOWERS:
        gaps = np.array([_distance(row.leader, getattr(row, name)) for row in TABLE1])
        spacing.append(Spacing(name, float(gaps.min()), float(gaps.mean()), float(gaps.max()),
                               slots[name]))
    return tuple(spacing)


def experiment_facts(run: Run) -> ExperimentFacts:
    """Table 1, the circle fits and the stated inputs, from the experiment as stated."""
    lines = table1_lines(run.data)
    table = fit_circle(np.array([r.time for r in TABLE1]), np.array([r.leader.x for r in TABLE1]),
                       np.array([r.leader.y for r in TABLE1]))
    leader = run.data.robots[run.data.leader]
    span = leader.time <= TABLE1[-1].time
    ours = fit_circle(leader.time[span], leader.x[span], leader.y[span])
    segment = run.scenario.formation.leader.profile.segments[0]
    nu = segment.nu if isinstance(segment, ConstantInputs) else math.nan
    start = run.scenario.initial.leader
    lap_length = 2.0 * math.pi * table.radius
    return ExperimentFacts(
        lines=lines,
        summary=table1_summary(lines),
        spacing=table1_spacing(run.scenario),
        start_headings=tuple(
            StartHeading(name, _wrapped_deg(float(run.data.robots[name].theta[0])),
                         _wrapped_deg(float(series.reference_theta[0])))
            for name, series in run.data.followers.items()),
        table_circle=table,
        our_circle=ours,
        stated=StatedInputs(STATED_EXPERIMENT_NU, STATED_EXPERIMENT_OMEGA,
                            lap_length / STATED_EXPERIMENT_NU,
                            STATED_EXPERIMENT_NU / STATED_EXPERIMENT_OMEGA,
                            2.0 * math.pi / STATED_EXPERIMENT_OMEGA),
        leader_nu=float(nu),
        leader_phi=float(np.rad2deg(start.phi)),
        leader_psi_start=float(_psi_deg(np.asarray(start.theta), np.asarray(start.phi))),
    )


def _stated(value: _N | None, follower: str, key: str) -> _N:
    """A metric the jamming comparison needs (a batch bag always has it: car status, finite
    angles); a null one is a broken run, said with the follower and key."""
    if value is None:
        msg = f"{follower}: metrics.json has null {key!r}"
        raise ValueError(msg)
    return value


def jam_rows(run: Run) -> tuple[JamRow, ...]:
    """One row per follower of the jamming comparison."""
    rows = []
    for spec in run.scenario.formation.followers:
        robot = run.data.robots[spec.name]
        metrics = run.metrics["followers"][spec.name]
        rows.append(JamRow(
            follower=spec.name,
            model=spec.robot.model.value,
            jam_angle=float(np.rad2deg(spec.robot.limits.jam_angle)),
            jam_events=_stated(metrics["jam_events"], spec.name, "jam_events"),
            jammed_time=_stated(metrics["jammed_time_s"], spec.name, "jammed_time_s"),
            # At the step, from odometry: a car status comes only every status period.
            first_jam=first_time(robot.time, driving_stuck(robot)),
            max_abs_phi=_stated(metrics["max_abs_phi_deg"], spec.name, "max_abs_phi_deg"),
            max_abs_yaw_rate=float(np.max(np.abs(robot.yaw_rate))),
            convergence_time=metrics["convergence_time_s"],
        ))
    return tuple(rows)


def summarise(runs: Mapping[RunSpec, Run], figures: Figures,
              versions: tuple[tuple[str, str], ...]) -> Findings:
    """The document's findings from its runs (every run of
    :func:`fwds_bringup.reproduction.runner.plan`), its figure paths and the versions to state."""
    simulation = as_stated(runs, SIMULATION)
    experiment = as_stated(runs, EXPERIMENT)
    return Findings(
        versions=versions,
        scenarios={name: as_stated(runs, name).scenario
                   for name in (SIMULATION, EXPERIMENT, JAMMING)},
        simulation=tuple(row for run in runs_of(runs, SIMULATION) for row in controller_rows(run)),
        experiment_rows=tuple(row for run in runs_of(runs, EXPERIMENT)
                              for row in controller_rows(run)),
        spiral=spiral_facts(simulation),
        experiment=experiment_facts(experiment),
        jamming=jam_rows(as_stated(runs, JAMMING)),
        figure4_run=ControllerName.FRONT_POINT.value,
        figures=figures,
    )
