"""The compiled batch simulator's driver: packs a formation into flat float64 arrays, runs
:mod:`fwds_kinematics.compiled.loop` and unpacks the samples into the :class:`SimResult` that
:func:`fwds_kinematics.batch.simulate` returns for the same inputs.

Importing this module imports numba (and loads or compiles the kernels); import it only when
the compiled engine is asked for (:mod:`fwds_kinematics.compiled.engine` does).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.batch import (
    FollowerTrace,
    Formation,
    InitialState,
    RobotTrace,
    SimResult,
    Timing,
)
from fwds_kinematics.chains import order_table
from fwds_kinematics.compiled import loop
from fwds_kinematics.compiled.kinematics import CONVENTIONAL, FWDS
from fwds_kinematics.compiled.laws import BACKSTEPPING, CASCADE, FRONT_POINT, PAPER
from fwds_kinematics.controllers import (
    BacksteppingGains,
    CascadeGains,
    ControllerName,
    FrontPointGains,
    PaperGains,
)
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Segment, Straight, Turn
from fwds_kinematics.reference import Feasibility, ReferenceKind
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams


class NotCompiledError(Exception):
    """The compiled engine cannot run this formation (the message says what)."""


_LAW_CODES = {ControllerName.PAPER: PAPER, ControllerName.BACKSTEPPING: BACKSTEPPING,
              ControllerName.CASCADE: CASCADE, ControllerName.FRONT_POINT: FRONT_POINT}
MODEL_CODES = {ModelKind.FWDS: FWDS, ModelKind.CONVENTIONAL: CONVENTIONAL}


def car_row(robot: RobotParams) -> list[float]:
    """The car's flat row (:mod:`fwds_kinematics.compiled.kinematics`)."""
    if robot.model not in MODEL_CODES:
        raise NotCompiledError(f"car model {robot.model.value!r} is not compiled")
    limits = robot.limits
    return [float(MODEL_CODES[robot.model]), robot.wheelbase, limits.max_speed,
            limits.max_steer_rate, limits.max_steer, limits.jam_angle]


def _gains(controller: ControllerSpec) -> list[float]:
    g = controller.gains
    if isinstance(g, PaperGains) and controller.name is ControllerName.PAPER:
        values = [g.k1, g.k2]
    elif isinstance(g, BacksteppingGains) and controller.name is ControllerName.BACKSTEPPING:
        values = [g.k1, g.k2, g.min_denominator]
    elif isinstance(g, CascadeGains) and controller.name is ControllerName.CASCADE:
        values = [g.k0, g.lam, g.lam**2, g.lam**3]
    elif isinstance(g, FrontPointGains) and controller.name is ControllerName.FRONT_POINT:
        values = [g.k_x, g.k_y, g.k_psi]
    else:
        raise NotCompiledError(f"controller {controller.name.value!r} with gains "
                          f"{type(g).__name__} is not compiled")
    return values + [0.0] * (4 - len(values))


def _segment(segment: Segment) -> list[float]:
    if isinstance(segment, ConstantInputs):
        return [loop.CONSTANT, segment.nu, segment.omega, 0.0, segment.duration]
    if isinstance(segment, Circle):
        sign = 1.0 if segment.turn is Turn.LEFT else -1.0
        return [loop.CIRCLE, segment.speed, segment.radius, sign, segment.duration]
    if isinstance(segment, Straight):
        return [loop.STRAIGHT, segment.speed, 0.0, 0.0, segment.duration]
    if isinstance(segment, FigureEight):
        return [loop.EIGHT, segment.speed, segment.period, 0.0, segment.duration]
    raise NotCompiledError(f"leader segment {type(segment).__name__} is not compiled")


def follower_row(spec_robot: RobotParams, controller: ControllerSpec) -> list[float]:
    """A follower's flat row: its car, law, reference and gains (:mod:`.loop`)."""
    if controller.reference not in (ReferenceKind.FEASIBLE, ReferenceKind.EQ11):
        raise NotCompiledError(f"reference {controller.reference.value!r} is not compiled")
    if controller.name not in _LAW_CODES:
        raise NotCompiledError(f"controller {controller.name.value!r} is not compiled")
    reference = loop.FEASIBLE if controller.reference is ReferenceKind.FEASIBLE else loop.EQ11
    return [*car_row(spec_robot), float(_LAW_CODES[controller.name]), float(reference),
            *_gains(controller)]


def check(formation: Formation) -> None:
    """Raise :class:`NotCompiledError` if any part of ``formation`` is not compiled."""
    if formation.safety_filter is not None:
        raise NotCompiledError("the safety filter is not compiled")
    car_row(formation.leader.robot)
    for segment in formation.leader.profile.segments:
        _segment(segment)
    for spec in formation.followers:
        follower_row(spec.robot, spec.controller)


def simulate_compiled(formation: Formation, initial: InitialState, timing: Timing) -> SimResult:
    """:func:`fwds_kinematics.batch.simulate` on the compiled kernels: the same inputs (initial
    postures and slots as floats or arrays of shape B) and the same :class:`SimResult`."""
    check(formation)
    specs = formation.followers
    shape = np.broadcast_shapes(
        *(np.shape(p.x) for p in (initial.leader, *initial.followers)),
        *(np.shape(f.slot.distance) for f in specs),
        *(np.shape(f.slot.bearing) for f in specs),
    )
    if len(shape) > 1:
        raise NotCompiledError(f"batch shape {shape}: the compiled engine takes () or (B,)")
    formation.check_batch_shape(shape)
    batch = int(np.prod(shape)) if shape else 1
    leader_car = np.array(car_row(formation.leader.robot), dtype=np.float64)
    segments = np.array([_segment(s) for s in formation.leader.profile.segments],
                        dtype=np.float64).reshape(-1, 5)
    rows = np.array([follower_row(f.robot, f.controller) for f in specs],
                    dtype=np.float64).reshape(len(specs), loop.FOLLOWER_FIELDS)
    count = len(specs)
    slots = np.zeros((batch, count, 4))
    followers0 = np.zeros((batch, count, 4))
    for i, spec in enumerate(specs):
        slots[:, i, 0] = np.broadcast_to(spec.slot.distance, shape).reshape(batch)
        slots[:, i, 1] = np.broadcast_to(spec.slot.bearing, shape).reshape(batch)
        followers0[:, i, :] = _pose_rows(initial.followers[i], shape, batch)
    plan = np.zeros((0, count, 4))
    if formation.plans:
        plan = np.empty((timing.steps + 1, count, 4))
        for i, table in enumerate(formation.slot_tables(timing.steps, timing.dt)):
            plan[:, i, :] = slots[0, i] if table is None else table
    retuned = np.zeros((0, count, loop.FOLLOWER_FIELDS))
    if formation.retunes:
        retuned = np.empty((timing.steps + 1, count, loop.FOLLOWER_FIELDS))
        for i, (spec, schedule) in enumerate(zip(specs, formation.controller_schedules(),
                                                 strict=True)):
            ends = [start for start, _ in schedule[1:]] + [timing.steps + 1]
            for (start, controller), end in zip(schedule, ends, strict=True):
                retuned[start:end, i, :] = follower_row(spec.robot, controller)
    sources = formation.source_table(timing.steps)
    order = order_table(sources)
    leader0 = _pose_rows(initial.leader, shape, batch)
    samples = timing.steps + 1
    leader_out = np.empty((loop.LEADER_CHANNELS, samples, batch))
    follower_out = np.empty((count, loop.FOLLOWER_CHANNELS_COUNT, samples, batch))
    dt, steps = float(timing.dt), int(timing.steps)
    every, distance = int(timing.control_every), float(timing.divergence_distance)
    if shape:
        # numpy squares arrays by a product (both_engines.square)
        loop.simulate_many(leader_car, segments, rows, slots, plan, retuned, sources, order,
                           leader0, followers0,
                           dt, steps, every, distance, leader_out, follower_out, 2.0, False)
    else:
        # and numpy scalars, one scenario's, through pow
        loop.simulate_block(leader_car, segments, rows, slots, plan, retuned, sources, order,
                            leader0, followers0, dt, steps, every, distance, leader_out,
                            follower_out, 2.0, True)

    def series(out: FloatArray, channel: str, names: tuple[str, ...]) -> FloatArray:
        values: FloatArray = out[names.index(channel)]
        return values if shape else values[:, 0]

    def car_trace(out: FloatArray, name: str, names: tuple[str, ...]) -> RobotTrace:
        def get(c: str) -> FloatArray:
            return series(out, c, names)
        return RobotTrace(name, Posture(get("p_x"), get("p_y"), get("p_theta"), get("p_phi")),
                          DriveInput(get("nu"), get("omega")), get("saturated") != 0.0,
                          get("jammed") != 0.0, get("car_saturated") != 0.0)

    traces = []
    for i, spec in enumerate(specs):
        out = follower_out[i]
        names = loop.FOLLOWER_CHANNELS

        def get(c: str, out: FloatArray = out) -> FloatArray:
            return series(out, c, loop.FOLLOWER_CHANNELS)

        traces.append(FollowerTrace(
            car=car_trace(out, spec.name, names),
            reference=Posture(get("r_x"), get("r_y"), get("r_theta"), get("r_phi")),
            position_error=get("position_error"),
            heading_error=get("heading_error"),
            frame_switches=get("frame_switches"),
            guarded=get("guarded") != 0.0,
            blown_up=get("blown_up") != 0.0,
            feasibility=Feasibility(*(get(f"f_{f.name}") != 0.0 for f in fields(Feasibility))),
            diverged=get("diverged") != 0.0,
        ))
    time = np.arange(samples, dtype=np.float64) * timing.dt
    return SimResult(time, car_trace(leader_out, formation.leader.name,
                                     loop.LEADER_OUT_CHANNELS),
                     tuple(traces))


def _pose_rows(posture: Posture, shape: tuple[int, ...], batch: int) -> FloatArray:
    return np.stack([np.broadcast_to(np.asarray(getattr(posture, f.name), dtype=np.float64),
                                     shape).reshape(batch) for f in fields(Posture)], axis=-1)
