"""The in-process batch simulator: a leader and N followers in closed loop, deterministic.

It runs exactly the functions the nodes run (:func:`fwds_kinematics.integrate.advance` for
every car, :func:`fwds_kinematics.leader.leader_input` for the leader's driver,
:func:`fwds_kinematics.follower.control` for each follower), in the order a lockstep run over
DDS performs them. Step ``k`` at ``t = k dt``: the leader's driver commands from posture ``k``
and broadcasts posture ``k`` with its applied inputs; each follower answers posture ``k`` (every
``control_every`` steps; commands are held in between); every car then advances by ``dt``.

Initial postures (and formation slots) may be arrays of shape ``(B,)``: B scenarios step at
once through the same code, which is the vectorised path for sweeps. One scenario is ``B = ()``.

A follower whose leader-posture link is impaired (``links``, :mod:`fwds_kinematics.link`)
answers with the newest posture its link has delivered by then
(:class:`fwds_kinematics.leader_input.LinkedLeader`), predicted forward by its age up to the
links' prediction horizon (:mod:`fwds_kinematics.prediction`), and on stale input slows to a
stop as the controller node does. A follower whose command link is impaired has its car apply
the newest command the link has delivered by then (by stamp), and stop (a zero command) with
none younger than the car's command timeout, as the car node does. A perfect link is the
plain loop above, unchanged.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray, IntArray
from fwds_kinematics.chains import (
    LEADER,
    ChainError,
    FollowChange,
    answer_order,
    broadcast_motion,
    follower_sources,
    order_table,
    source_table,
)
from fwds_kinematics.follower import (
    ControllerSpec,
    FollowerMemory,
    FollowerReport,
    FollowerSpec,
    control,
    start,
)
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.integrate import advance
from fwds_kinematics.leader import Profile, drive
from fwds_kinematics.leader_input import (
    COMMAND_TIMEOUT,
    STALE_TIMEOUT,
    LinkedInput,
    Value,
    slow_to_stop,
    stop_decel,
)
from fwds_kinematics.link import COMMAND_STREAMS, Delivery, Links, LinkSpec
from fwds_kinematics.obstacles import Obstacle
from fwds_kinematics.prediction import predict
from fwds_kinematics.reference import Feasibility
from fwds_kinematics.reshape import SlotPlan, plan_table
from fwds_kinematics.retune import ControllerChange, controller_at, controllers_by_step
from fwds_kinematics.safety import PAIR_SHARE, Guard, Neighbour, SafetySpec, Surroundings, guarded
from fwds_kinematics.state import DriveInput, Posture, RobotParams


@dataclass(frozen=True)
class LeaderSpec:
    """The leader: its name (ROS namespace), car and motion profile."""

    name: str
    robot: RobotParams
    profile: Profile


@dataclass(frozen=True)
class Formation:
    """A leader and its followers; ``plans``, if any, one per follower (None: its slot holds),
    move the followers' slots during the run (a scenario's events,
    :mod:`fwds_kinematics.reshape`), for one scenario only (no batch shape)."""

    leader: LeaderSpec
    followers: tuple[FollowerSpec, ...]
    plans: tuple[SlotPlan | None, ...] = ()
    retunes: tuple[tuple[ControllerChange, ...], ...] = ()
    """If any, one per follower: its law or gain changes, in step order (:mod:`.retune`)."""
    refollows: tuple[tuple[FollowChange, ...], ...] = ()
    """If any, one per follower: whom it follows from a step on, in step order (:mod:`.chains`)."""
    safety: SafetySpec | None = None
    """The safety settings (None: none): with ``enabled``, the filter every follower's
    command passes through (:mod:`.safety`)."""
    obstacles: tuple[Obstacle, ...] = ()
    """The static obstacles the filter keeps the followers clear of."""

    def __post_init__(self) -> None:
        self.sources()
        for name in ("plans", "retunes", "refollows"):
            given = getattr(self, name)
            if given and len(given) != len(self.followers):
                raise ValueError(f"Formation.{name}: one per follower "
                                 f"({len(self.followers)}), got {len(given)}")

    @property
    def safety_filter(self) -> SafetySpec | None:
        """The safety filter's settings if it is on."""
        return self.safety if self.safety is not None and self.safety.enabled else None

    def check_batch_shape(self, shape: tuple[int, ...]) -> None:
        """Refuse (ValueError) a batch ``shape`` for a formation that changes during the run:
        its plans and retunes are one scenario's."""
        if (self.plans or self.retunes or self.refollows or self.safety_filter) and shape:
            raise ValueError(f"a formation that changes during the run runs one scenario, "
                             f"not a batch {shape}")

    def sources(self) -> tuple[int, ...]:
        """Each follower's source at the start (:func:`sources_of`; ValueError if a follower
        does not reach the leader)."""
        return follower_sources(self.leader.name, self.followers)

    def broadcasters(self) -> tuple[str, ...]:
        """The followers that broadcast their posture (:func:`broadcast_motion`): every one
        with the safety filter on (the others' filters keep clear of it), else those some
        follower follows during the run."""
        followed = {spec.follows for spec in self.followers} | {
            change.follows for changes in self.refollows for change in changes}
        return tuple(spec.name for spec in self.followers
                     if spec.name in followed or self.safety_filter is not None)

    def source_table(self, steps: int) -> IntArray:
        """Each follower's source at every step (:func:`source_table`); ValueError if a change
        leaves a follower that does not reach the leader."""
        names = [spec.name for spec in self.followers]
        index = {name: i for i, name in enumerate(names)} | {self.leader.name: LEADER}
        for change in (change for changes in self.refollows for change in changes):
            if change.follows not in index:
                raise ChainError(f"a follows change to {change.follows!r}, which is neither "
                                 f"the leader nor a follower", change.follows)
        changes = [[(change.step, index[change.follows]) for change in follower_changes]
                   for follower_changes in self.refollows]
        table = source_table(self.sources(), changes, steps)
        for row in {tuple(row) for row in table.tolist()}:
            answer_order(row, names)
        return table

    def controller_schedules(self) -> list[list[tuple[int, ControllerSpec]]]:
        """Each follower's controller by step (:func:`controllers_by_step`)."""
        retunes = self.retunes or ((),) * len(self.followers)
        return [controllers_by_step(spec.controller, changes)
                for spec, changes in zip(self.followers, retunes, strict=True)]

    def slot_tables(self, steps: int, dt: float) -> list[FloatArray | None]:
        """Each follower's slot at every step (:func:`plan_table`), None where it holds."""
        plans = self.plans or (None,) * len(self.followers)
        return [None if plan is None else plan_table(spec.slot, plan, steps, dt)
                for spec, plan in zip(self.followers, plans, strict=True)]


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
    """A limit cut the command: the car's own, or its driver's or controller's before it."""
    jammed: BoolArray
    car_saturated: BoolArray
    """The car's own limits cut the command it was given (what a car node's status says)."""


@dataclass(frozen=True)
class LinkTrace:
    """What a follower's impaired link (``spec``) did: every copy received, in order
    (``deliveries``: message ``i`` is the one sent at step ``i``), and at each sample whether
    the receiver was on stale input (the controller slowing to a stop; the car stopped on its
    command timeout), how old (s) the value it used was (NaN before the first), and so far the
    copies it dropped as duplicates or overtaken and refused as corrupted."""

    spec: LinkSpec
    deliveries: tuple[Delivery, ...]
    stale: BoolArray
    age: FloatArray
    duplicates: FloatArray
    out_of_order: FloatArray
    corrupted: FloatArray


@dataclass(frozen=True)
class PlannerTrace:
    """What an mpc follower's solves did at each sample: the solve's wall time (s; NaN where
    no solve answered the sample) and the samples so far whose plan could not be solved
    (:mod:`fwds_kinematics.controllers.mpc`)."""

    solve_time: FloatArray
    fallbacks: FloatArray


@dataclass(frozen=True)
class SafetyTrace:
    """What a follower's safety filter did at each sample: whether it changed the command,
    whether no command kept every barrier (the car stopped), whether the follower was in
    separation hold or deadlock (:mod:`fwds_kinematics.safety`), and whom the tightest
    barrier was with (a robot's name, ``obstacle``, or "")."""

    active: BoolArray
    infeasible: BoolArray
    hold: BoolArray
    deadlock: BoolArray
    binding: tuple[str, ...]


@dataclass(frozen=True)
class FollowerTrace:
    """A follower's car trace plus its controller's view at each sample (and its link's, if
    impaired)."""

    car: RobotTrace
    reference: Posture
    position_error: FloatArray
    heading_error: FloatArray
    frame_switches: FloatArray
    guarded: BoolArray
    blown_up: BoolArray
    feasibility: Feasibility
    diverged: BoolArray
    link: LinkTrace | None = None
    """Its posture link's, if impaired."""
    command_link: LinkTrace | None = None
    """Its command link's, if impaired."""
    sent_command: DriveInput | None = None
    """With an impaired command link: the controller's commands, one per step (the car's
    ``command`` is what it applied of what arrived)."""
    safety: SafetyTrace | None = None
    """With the safety filter on: what it did."""
    planner: PlannerTrace | None = None
    """On the mpc law (at any step): its solves."""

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
                      s["saturated"], s["jammed"], s["car_saturated"])


def _no_report(shape: tuple[int, ...]) -> FollowerReport:
    """What a follower reports before its first leader posture: nothing to measure against."""
    nan, clear = np.full(shape, np.nan), np.zeros(shape, dtype=np.bool_)
    return FollowerReport(Posture(nan, nan, nan, nan), nan, nan, clear, clear, clear,
                          Feasibility.none(shape), clear, clear)


def simulate(formation: Formation, initial: InitialState, timing: Timing,
             links: Links | None = None) -> SimResult:
    """Run the closed loop for ``timing.steps`` steps and return every sample; ``links`` gives
    followers' leader-posture links (perfect without)."""
    leader = formation.leader
    shape = np.broadcast_shapes(
        *(np.shape(p.x) for p in (initial.leader, *initial.followers)),
        *(np.shape(f.slot.distance) for f in formation.followers),
        *(np.shape(f.slot.bearing) for f in formation.followers),
    )
    formation.check_batch_shape(shape)
    tables = formation.slot_tables(timing.steps, timing.dt)
    schedules = formation.controller_schedules()
    following = formation.source_table(timing.steps)
    orders = order_table(following)
    broadcasting = formation.broadcasters()
    followed = {i for i, spec in enumerate(formation.followers) if spec.name in broadcasting}
    samples = timing.steps + 1
    lead_rec = _Recorder(samples, shape)
    follow_recs = [_Recorder(samples, shape) for _ in formation.followers]
    leader_posture = _broadcast(initial.leader, shape)
    postures = [_broadcast(p, shape) for p in initial.followers]
    count = len(formation.followers)
    memories: list[FollowerMemory | None] = [None] * count
    commands = [DriveInput(np.zeros(shape), np.zeros(shape)) for _ in range(count)]
    reports = [_no_report(shape) for _ in range(count)]
    control_dt = timing.dt * timing.control_every
    links = links or Links()
    views = {i: LinkedInput[LeaderMotion](links.of(spec.name), i, timing.dt)
             for i, spec in enumerate(formation.followers)
             if not links.of(spec.name).perfect}
    command_views = {
        i: LinkedInput[DriveInput](links.command_of(spec.name), COMMAND_STREAMS + i, timing.dt)
        for i, spec in enumerate(formation.followers) if not links.command_of(spec.name).perfect}
    stopped = DriveInput(np.zeros(shape), np.zeros(shape))
    guard = None if formation.safety_filter is None else _Guard(formation, timing.dt)

    for k in range(samples):
        t = k * timing.dt
        driven = drive(leader.profile, leader.robot, leader_posture, t, timing.dt)
        lead_step = advance(leader.robot, leader_posture, driven.command, timing.dt)
        applied = lead_step.applied
        _record_posture(lead_rec, k, "p_", leader_posture)
        lead_rec.put(k, nu=applied.nu, omega=applied.omega,
                     saturated=driven.saturated | lead_step.saturated, jammed=lead_step.jammed,
                     car_saturated=lead_step.saturated)
        broadcasts = {LEADER: driven.motion}
        next_postures = list(postures)
        for i in orders[k].tolist():
            spec = formation.followers[i]
            motion = broadcasts[int(following[k, i])]
            table = tables[i]
            if table is not None:
                spec = dataclasses.replace(spec, slot=Slot(*map(float, table[k])))
            if len(schedules[i]) > 1:
                spec = dataclasses.replace(spec, controller=controller_at(schedules[i], k))
            rec, view = follow_recs[i], views.get(i)
            around = None if guard is None else guard.surroundings(i)
            if view is None:
                if k == 0:
                    memories[i] = start(spec, motion, postures[i])
                if k % timing.control_every == 0:
                    commands[i], memories[i], reports[i] = control(
                        spec, _started(memories[i]), motion, postures[i], control_dt,
                        timing.divergence_distance, around)
            else:
                view.broadcast(motion)
                view.receive(k)
                stale = view.stale(k, STALE_TIMEOUT)
                if k % timing.control_every == 0:
                    heard = view.newest.value
                    if heard is None or stale:
                        commands[i] = slow_to_stop(commands[i], stop_decel(spec.robot),
                                                   control_dt)
                    else:
                        heard = predict(heard, min(view.age(k), links.prediction_horizon),
                                        timing.dt)
                        memory = memories[i] or start(spec, heard, postures[i])
                        commands[i], memories[i], reports[i] = control(
                            spec, memory, heard, postures[i], control_dt,
                            timing.divergence_distance, around)
                _record_link(rec, k, "", view, shape, STALE_TIMEOUT)
            sent = commands[i] if guard is None or around is None else guard.filter(
                i, spec.robot, postures[i], commands[i], around)
            if guard is not None:
                guard.record(rec, k, i)
            if i in followed:
                broadcasts[i] = broadcast_motion(spec.robot, postures[i], sent)
            memory_now = memories[i]
            _record_posture(rec, k, "r_", reports[i].reference)
            rec.put(k, position_error=reports[i].position_error,
                    heading_error=reports[i].heading_error, guarded=reports[i].guarded,
                    blown_up=reports[i].blown_up,
                    frame_switches=np.zeros(shape) if memory_now is None
                    else memory_now.frame_switches, solve_time=reports[i].solve_time,
                    fallbacks=np.zeros(shape) if memory_now is None
                    else np.full(shape, float(memory_now.plan.fallbacks)),
                    **{f"f_{f.name}": getattr(reports[i].feasibility, f.name)
                       for f in fields(Feasibility)})
            # A later sample reuses this step's report without solving again.
            reports[i] = reports[i].reused()
            applied = sent
            command_view = command_views.get(i)
            if command_view is not None:
                applied = _over_command_link(command_view, sent, k, stopped)
                _record_link(rec, k, "cmd_", command_view, shape, COMMAND_TIMEOUT)
                rec.put(k, sent_nu=sent.nu, sent_omega=sent.omega)
            step = advance(spec.robot, postures[i], applied, timing.dt)
            _record_posture(rec, k, "p_", postures[i])
            rec.put(k, nu=step.applied.nu, omega=step.applied.omega,
                    saturated=step.saturated | reports[i].saturated, jammed=step.jammed,
                    car_saturated=step.saturated,
                    diverged=np.zeros(shape, dtype=np.bool_) if memory_now is None
                    else memory_now.diverged)
            next_postures[i] = step.posture
        if guard is not None:
            guard.heard(driven.motion, formation, postures)
        postures = next_postures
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
            link=_link_trace(rec, "", views[i]) if i in views else None,
            command_link=(_link_trace(rec, "cmd_", command_views[i]) if i in command_views
                          else None),
            sent_command=(DriveInput(rec.series["sent_nu"], rec.series["sent_omega"])
                          if i in command_views else None),
            safety=None if guard is None else guard.trace(rec, i),
            planner=_planner_trace(rec),
        )
        for i, (spec, rec) in enumerate(zip(formation.followers, follow_recs, strict=True))
    )
    time = np.arange(samples, dtype=np.float64) * timing.dt
    return SimResult(time, _car_trace(lead_rec, leader.name), follower_traces)


class _Guard:
    """The followers' safety filters over a run (:mod:`fwds_kinematics.safety`): each step
    every follower filters its command from every other robot's broadcast of the step
    before, predicted a step forward (what a node has heard by then), and the obstacles."""

    def __init__(self, formation: Formation, dt: float) -> None:
        assert formation.safety_filter is not None
        self._spec, self._obstacles, self._dt = formation.safety_filter, formation.obstacles, dt
        self._leader = formation.leader
        self._followers = formation.followers
        self._heard: list[LeaderMotion] = []
        """The leader's and each follower's broadcast of the step before (none at step 0)."""
        self._guards = [Guard() for _ in self._followers]
        self._bindings: list[list[str]] = [[] for _ in self._followers]
        names = [spec.name for spec in self._followers]
        self._later = [frozenset(names[i + 1:]) for i in range(len(names))]
        """Each follower's followers listed after it (which yield to it)."""

    def surroundings(self, i: int) -> Surroundings:
        """What follower ``i`` keeps clear of this step: the others as heard, the obstacles."""
        neighbours = () if not self._heard else tuple(
            Neighbour(name, car, predict(motion, self._dt, self._dt), share)
            for name, car, motion, share in self._others(i))
        return Surroundings(self._spec, neighbours, self._obstacles)

    def filter(self, i: int, robot: RobotParams, posture: Posture, nominal: DriveInput,
               around: Surroundings) -> DriveInput:
        """Follower ``i``'s command: ``nominal`` filtered, clear of ``around``."""
        done, self._guards[i] = guarded(self._guards[i], self._spec, robot, posture, nominal,
                                        around.neighbours, around.obstacles, self._dt,
                                        self._later[i])
        self._bindings[i].append(done.binding)
        return done.command

    def _others(self, i: int) -> list[tuple[str, RobotParams, LeaderMotion, float]]:
        leader = self._leader
        return [(leader.name, leader.robot, self._heard[0], 0.0), *(
            (spec.name, spec.robot, self._heard[j + 1], PAIR_SHARE)
            for j, spec in enumerate(self._followers) if j != i)]

    def record(self, rec: _Recorder, k: int, i: int) -> None:
        guard, spec = self._guards[i], self._spec
        done = guard.last
        assert done is not None
        rec.put(k, safety_active=np.asarray(done.active),
                safety_infeasible=np.asarray(done.infeasible),
                safety_hold=np.asarray(guard.hold(spec)),
                safety_deadlock=np.asarray(guard.deadlock(spec, self._followers[i].robot)))

    def heard(self, leader: LeaderMotion, formation: Formation, postures: list[Posture]
              ) -> None:
        """Every robot's broadcast of the step just answered, for the next step's filters."""
        commands = [guard.last.command if guard.last is not None else DriveInput.of(0.0, 0.0)
                    for guard in self._guards]
        self._heard = [leader, *(broadcast_motion(spec.robot, posture, command)
                                 for spec, posture, command in zip(
                                     formation.followers, postures, commands, strict=True))]

    def trace(self, rec: _Recorder, i: int) -> SafetyTrace:
        s = rec.series
        return SafetyTrace(s["safety_active"], s["safety_infeasible"], s["safety_hold"],
                           s["safety_deadlock"], tuple(self._bindings[i]))


def _planner_trace(recorder: _Recorder) -> PlannerTrace | None:
    """A follower's solves, if it solved any (it ran the mpc law)."""
    solve_time = recorder.series["solve_time"]
    if not np.any(np.isfinite(solve_time)):
        return None
    return PlannerTrace(solve_time, recorder.series["fallbacks"])


def _started(memory: FollowerMemory | None) -> FollowerMemory:
    assert memory is not None  # a follower on a perfect link starts at step 0
    return memory


def _over_command_link(view: LinkedInput[DriveInput], command: DriveInput, k: int,
                       stopped: DriveInput) -> DriveInput:
    """What the car applies at step ``k`` of the commands sent over its link: the newest
    arrived, or a stop without one younger than the command timeout."""
    view.broadcast(command)
    view.receive(k)
    newest = view.newest.value
    return stopped if newest is None or view.stale(k, COMMAND_TIMEOUT) else newest


def _record_link(recorder: _Recorder, k: int, prefix: str, view: LinkedInput[Value],
                 shape: tuple[int, ...], timeout: float) -> None:
    recorder.put(k, **{
        f"{prefix}link_stale": np.broadcast_to(view.stale(k, timeout), shape),
        f"{prefix}link_age": np.full(shape, view.age(k)),
        f"{prefix}link_duplicates": np.full(shape, float(view.duplicates)),
        f"{prefix}link_out_of_order": np.full(shape, float(view.out_of_order)),
        f"{prefix}link_corrupted": np.full(shape, float(view.corrupted))})


def _link_trace(recorder: _Recorder, prefix: str, view: LinkedInput[Value]) -> LinkTrace:
    s = {key.removeprefix(prefix): series for key, series in recorder.series.items()
         if key.startswith(prefix)}
    return LinkTrace(view.spec, tuple(view.received), s["link_stale"], s["link_age"],
                     s["link_duplicates"], s["link_out_of_order"], s["link_corrupted"])


def _broadcast(posture: Posture, shape: tuple[int, ...]) -> Posture:
    return Posture(*(np.broadcast_to(getattr(posture, f.name), shape).astype(np.float64)
                     for f in fields(Posture)))
