"""The in-process batch simulator: a leader and N followers in closed loop, deterministic.

It runs exactly the functions the nodes run (:func:`fwds_kinematics.integrate.advance` for
every car, :func:`fwds_kinematics.leader.leader_input` for the leader's driver,
:func:`fwds_kinematics.follower.control` for each follower), in the order a lockstep run over
DDS performs them. Step ``k`` at ``t = k dt``: the leader's driver commands from posture ``k``
and broadcasts posture ``k`` with its applied inputs; each follower answers posture ``k`` (every
``control_every`` steps; commands are held in between); every car then advances by ``dt``.

Initial postures (and formation slots) may be arrays of shape ``(B,)``: B scenarios step at
once through the same code, which is the vectorised path for sweeps. One scenario is ``B = ()``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.follower import (
    FollowerMemory,
    FollowerReport,
    FollowerSpec,
    control,
    start,
)
from fwds_kinematics.integrate import advance
from fwds_kinematics.leader import Profile, drive
from fwds_kinematics.reference import Feasibility
from fwds_kinematics.state import DriveInput, Posture, RobotParams


@dataclass(frozen=True)
class LeaderSpec:
    """The leader: its name (ROS namespace), car and motion profile."""

    name: str
    robot: RobotParams
    profile: Profile


@dataclass(frozen=True)
class Formation:
    """A leader and its followers."""

    leader: LeaderSpec
    followers: tuple[FollowerSpec, ...]


@dataclass(frozen=True)
class Timing:
    """Integration step ``dt`` (s), run length ``duration`` (s), control period in steps, and
    the position error (m) beyond which a follower counts as diverged and is stopped (as it is
    on a command that is not finite)."""

    dt: float
    duration: float
    control_every: int = 1
    divergence_distance: float = 50.0

    @property
    def steps(self) -> int:
        """Number of integration steps."""
        return round(self.duration / self.dt)


@dataclass(frozen=True)
class InitialState:
    """Initial postures of the leader and of each follower (floats, or arrays of shape B)."""

    leader: Posture
    followers: tuple[Posture, ...]


@dataclass(frozen=True)
class RobotTrace:
    """A car's samples at ``t_k = k dt``, k = 0..steps: posture, the command answering that
    posture (the input applied over the next step, after limits), and what its car did."""

    name: str
    posture: Posture
    command: DriveInput
    saturated: BoolArray
    jammed: BoolArray


@dataclass(frozen=True)
class FollowerTrace:
    """A follower's car trace plus its controller's view at each sample."""

    car: RobotTrace
    reference: Posture
    position_error: FloatArray
    heading_error: FloatArray
    frame_switches: FloatArray
    guarded: BoolArray
    blown_up: BoolArray
    feasibility: Feasibility
    diverged: BoolArray

    @property
    def infeasible(self) -> BoolArray:
        """Samples where the reference could not be followed."""
        return self.feasibility.infeasible


@dataclass(frozen=True)
class SimResult:
    """A whole run: sample times (s), the leader's trace and each follower's."""

    time: FloatArray
    leader: RobotTrace
    followers: tuple[FollowerTrace, ...]


class _Recorder:
    """Preallocated sample arrays, one per named series."""

    def __init__(self, samples: int, shape: tuple[int, ...]) -> None:
        self._samples = samples
        self._shape = shape
        self.series: dict[str, np.ndarray] = {}

    def put(self, k: int, **values: FloatArray | BoolArray) -> None:
        for key, value in values.items():
            if key not in self.series:
                dtype = np.bool_ if np.asarray(value).dtype == np.bool_ else np.float64
                self.series[key] = np.zeros((self._samples, *self._shape), dtype=dtype)
            self.series[key][k] = value

    def posture(self, prefix: str) -> Posture:
        return Posture(*(self.series[f"{prefix}{f.name}"] for f in fields(Posture)))


def _record_posture(recorder: _Recorder, k: int, prefix: str, posture: Posture) -> None:
    recorder.put(k, **{f"{prefix}{f.name}": getattr(posture, f.name) for f in fields(Posture)})


def _car_trace(recorder: _Recorder, name: str) -> RobotTrace:
    s = recorder.series
    return RobotTrace(name, recorder.posture("p_"), DriveInput(s["nu"], s["omega"]),
                      s["saturated"], s["jammed"])


def simulate(formation: Formation, initial: InitialState, timing: Timing) -> SimResult:
    """Run the closed loop for ``timing.steps`` steps and return every sample."""
    leader = formation.leader
    shape = np.broadcast_shapes(
        *(np.shape(p.x) for p in (initial.leader, *initial.followers)),
        *(np.shape(f.slot.distance) for f in formation.followers),
        *(np.shape(f.slot.bearing) for f in formation.followers),
    )
    samples = timing.steps + 1
    lead_rec = _Recorder(samples, shape)
    follow_recs = [_Recorder(samples, shape) for _ in formation.followers]
    leader_posture = _broadcast(initial.leader, shape)
    postures = [_broadcast(p, shape) for p in initial.followers]
    memories: list[FollowerMemory] = []
    commands: list[DriveInput] = []
    reports: list[FollowerReport] = []
    control_dt = timing.dt * timing.control_every

    for k in range(samples):
        t = k * timing.dt
        driven = drive(leader.profile, leader.robot, leader_posture, t, timing.dt)
        lead_step = advance(leader.robot, leader_posture, driven.command, timing.dt)
        applied, motion = lead_step.applied, driven.motion
        _record_posture(lead_rec, k, "p_", leader_posture)
        lead_rec.put(k, nu=applied.nu, omega=applied.omega,
                     saturated=driven.saturated | lead_step.saturated, jammed=lead_step.jammed)
        for i, spec in enumerate(formation.followers):
            if k == 0:
                memories.append(start(spec, motion, postures[i]))
            if k % timing.control_every == 0:
                command, memories[i], report = control(spec, memories[i], motion, postures[i],
                                                       control_dt, timing.divergence_distance)
                if k == 0:
                    commands.append(command)
                    reports.append(report)
                else:
                    commands[i], reports[i] = command, report
            rec = follow_recs[i]
            _record_posture(rec, k, "r_", reports[i].reference)
            rec.put(k, position_error=reports[i].position_error,
                    heading_error=reports[i].heading_error, guarded=reports[i].guarded,
                    blown_up=reports[i].blown_up,
                    frame_switches=memories[i].frame_switches,
                    **{f"f_{f.name}": getattr(reports[i].feasibility, f.name)
                       for f in fields(Feasibility)})
            step = advance(spec.robot, postures[i], commands[i], timing.dt)
            _record_posture(rec, k, "p_", postures[i])
            rec.put(k, nu=step.applied.nu, omega=step.applied.omega,
                    saturated=step.saturated | reports[i].saturated, jammed=step.jammed,
                    diverged=memories[i].diverged)
            postures[i] = step.posture
        leader_posture = lead_step.posture

    follower_traces = tuple(
        FollowerTrace(
            car=_car_trace(rec, spec.name),
            reference=rec.posture("r_"),
            position_error=rec.series["position_error"],
            heading_error=rec.series["heading_error"],
            frame_switches=rec.series["frame_switches"],
            guarded=rec.series["guarded"],
            blown_up=rec.series["blown_up"],
            feasibility=Feasibility(*(rec.series[f"f_{f.name}"] for f in fields(Feasibility))),
            diverged=rec.series["diverged"],
        )
        for spec, rec in zip(formation.followers, follow_recs, strict=True)
    )
    time = np.arange(samples, dtype=np.float64) * timing.dt
    return SimResult(time, _car_trace(lead_rec, leader.name), follower_traces)


def _broadcast(posture: Posture, shape: tuple[int, ...]) -> Posture:
    return Posture(*(np.broadcast_to(getattr(posture, f.name), shape).astype(np.float64)
                     for f in fields(Posture)))
