"""One follower's control step: eq. (11) target, reference, frame, law, limits.

This is the code the follower controller node runs and the batch simulator runs, so both give
the same numbers. :func:`start` makes the follower's memory from the first leader message;
:func:`control` is called once per control period and returns the command to publish.
Fields may be arrays: a batch of followers (or of scenarios) steps at once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from fwds_kinematics.angles import circular_mean, wrap
from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.controllers import LAWS, MPC_FALLBACK, ControllerName, Gains, LawOutput
from fwds_kinematics.controllers.mpc import MpcGains, MpcPlan, solve, targets
from fwds_kinematics.formation import LeaderMotion, Slot, position_error
from fwds_kinematics.frame import choose_frame, rotate
from fwds_kinematics.integrate import saturate
from fwds_kinematics.models import MODELS
from fwds_kinematics.reference import (
    Feasibility,
    Reference,
    ReferenceKind,
    TrailerState,
    eq11_reference,
    feasible_reference,
    start_trailer,
)
from fwds_kinematics.safety import Surroundings
from fwds_kinematics.state import DriveInput, Posture, RobotParams

BLOW_UP_FACTOR = 1e3
"""A raw command beyond this many times the actuator limit (or not finite) counts as a blow-up."""


@dataclass(frozen=True)
class ControllerSpec:
    """A law by name, its gains and the reference it tracks."""

    name: ControllerName
    gains: Gains
    reference: ReferenceKind


@dataclass(frozen=True)
class FollowerSpec:
    """One follower: its name (ROS namespace), car, formation slot and controller, and the
    robot it holds its slot behind by name (None: the leader; :mod:`fwds_kinematics.chains`)."""

    name: str
    robot: RobotParams
    slot: Slot
    controller: ControllerSpec
    follows: str | None = None


@dataclass(frozen=True)
class FollowerMemory:
    """What a follower's controller carries from step to step. ``diverged`` latches: once a
    command is not finite or the position error passes the divergence distance, the follower
    is commanded to stop for the rest of the run."""

    trailer: TrailerState
    beta: FloatArray
    frame_switches: FloatArray
    diverged: BoolArray
    plan: MpcPlan = field(default_factory=MpcPlan)
    """An mpc follower's last plan and counts (:mod:`fwds_kinematics.controllers.mpc`)."""


@dataclass(frozen=True)
class FollowerReport:
    """What one control step saw and did (for diagnostics and metrics)."""

    reference: Posture
    position_error: FloatArray
    heading_error: FloatArray
    frame_switched: BoolArray
    guarded: BoolArray
    saturated: BoolArray
    feasibility: Feasibility
    blown_up: BoolArray
    """The raw command was not finite or beyond BLOW_UP_FACTOR times its limit."""
    not_finite: BoolArray
    """The raw command was not finite (the car would refuse it)."""
    solve_time: FloatArray = field(default_factory=lambda: np.asarray(np.nan))
    """An mpc follower's solve's wall time (s); NaN for the closed-form laws."""
    fell_back: BoolArray = field(default_factory=lambda: np.asarray(False))
    """An mpc follower's plan could not be solved and :data:`MPC_FALLBACK` took the step."""

    @property
    def infeasible(self) -> BoolArray:
        """Where the reference cannot be followed (see :class:`Feasibility`)."""
        return self.feasibility.infeasible

    def reused(self) -> FollowerReport:
        """This report as a later sample without a control step of its own sees it (between
        control steps, or while the input is stale): the errors it measured stand, but no
        solve happened, so the planner's solve time is NaN and nothing fell back."""
        return dataclasses.replace(self, solve_time=np.asarray(np.nan),
                                   fell_back=np.asarray(False))


def start(spec: FollowerSpec, leader: LeaderMotion, posture: Posture) -> FollowerMemory:
    """The controller's memory at its first leader message."""
    if spec.controller.reference is ReferenceKind.FEASIBLE:
        trailer = start_trailer(leader, spec.slot, spec.robot.wheelbase)
    else:
        trailer = TrailerState(leader.posture.theta, leader.posture.theta + leader.posture.phi)
    theta_d = np.broadcast_to(trailer.theta_d, np.broadcast_shapes(
        np.shape(trailer.theta_d), np.shape(posture.theta)))
    beta = circular_mean(posture.theta, theta_d)
    return FollowerMemory(trailer, beta, np.zeros(np.shape(beta)),
                          np.zeros(np.shape(beta), dtype=np.bool_))


def _reference(
    spec: FollowerSpec, memory: FollowerMemory, leader: LeaderMotion, dt: float
) -> tuple[Reference, TrailerState, Feasibility]:
    if spec.controller.reference is ReferenceKind.EQ11:
        reference = eq11_reference(leader, spec.slot)
        return reference, memory.trailer, Feasibility.none(np.shape(reference.nu))
    return feasible_reference(
        leader, spec.slot, memory.trailer, spec.robot.wheelbase, spec.robot.limits.max_steer, dt
    )


def control(
    spec: FollowerSpec, memory: FollowerMemory, leader: LeaderMotion, posture: Posture,
    dt: float, divergence_distance: float = float("inf"), around: Surroundings | None = None,
    budget: float | None = None,
) -> tuple[DriveInput, FollowerMemory, FollowerReport]:
    """One control step of length ``dt`` (s): the command, the next memory, the report. The
    planner plans clear of ``around`` (the safety filter's view, where it is on) within
    ``budget`` s of wall time (None: its iteration count only); the closed-form laws need
    neither."""
    law = LAWS[spec.controller.name]
    reference, trailer, feasibility = _reference(spec, memory, leader, dt)
    ref = reference.posture
    beta, switched = memory.beta, np.zeros(np.shape(memory.beta), dtype=np.bool_)
    if law.rotates_frame:
        beta, switched = choose_frame(memory.beta, posture.theta, ref.theta)
        seen = rotate(posture, beta)
        reference = Reference(rotate(ref, beta), reference.nu, reference.omega, reference.psi_rate)
    else:
        seen = posture
    plan, solve_time, fell_back = memory.plan, np.asarray(np.nan), np.asarray(False)
    if law.run is None:
        out, plan, solve_time, fell_back = _planned(spec, memory.plan, leader, posture,
                                                    reference, dt, around, budget)
    else:
        out = law.run(spec.controller.gains, seen, reference, spec.robot.wheelbase)
    limits = spec.robot.limits
    nu = MODELS[spec.robot.model].drive_speed(out.front_speed, posture.phi)
    not_finite = ~np.isfinite(nu) | ~np.isfinite(out.omega)
    with np.errstate(invalid="ignore"):
        blown_up = not_finite | (np.abs(nu) > BLOW_UP_FACTOR * limits.max_speed) | (
            np.abs(out.omega) > BLOW_UP_FACTOR * limits.max_steer_rate)
    limited = saturate(DriveInput(nu, out.omega), posture.phi, limits, dt)
    report = FollowerReport(
        reference=ref,
        position_error=position_error(posture, ref),
        heading_error=wrap(posture.theta - ref.theta),
        frame_switched=np.asarray(switched),
        guarded=out.guarded,
        saturated=limited.saturated,
        feasibility=feasibility,
        blown_up=np.asarray(blown_up),
        not_finite=np.asarray(not_finite),
        solve_time=solve_time,
        fell_back=fell_back,
    )
    diverged = memory.diverged | not_finite | (report.position_error > divergence_distance)
    command = DriveInput(np.where(diverged, 0.0, limited.command.nu),
                         np.where(diverged, 0.0, limited.command.omega))
    next_memory = FollowerMemory(trailer, beta, memory.frame_switches + switched,
                                 np.asarray(diverged), plan)
    return command, next_memory, report


def _planned(spec: FollowerSpec, plan: MpcPlan, leader: LeaderMotion, posture: Posture,
             reference: Reference, dt: float, around: Surroundings | None,
             budget: float | None) -> tuple[LawOutput, MpcPlan, FloatArray, BoolArray]:
    """The planner's step (:mod:`fwds_kinematics.controllers.mpc`): its first input as the
    front point's speed, or the fallback law's on the reference where it could not solve."""
    if np.shape(posture.x) != ():
        raise ValueError(f"the mpc controller runs one scenario at a time, not a batch "
                         f"{np.shape(posture.x)}")
    gains = spec.controller.gains
    assert isinstance(gains, MpcGains)
    step = solve(gains, spec.robot, posture, targets(leader, spec.slot, gains), plan, dt,
                 around, budget)
    if step.fell_back:
        fallback = LAWS[MPC_FALLBACK]
        assert fallback.run is not None
        out = fallback.run(fallback.gains_type(), posture, reference, spec.robot.wheelbase)
    else:
        speed = MODELS[spec.robot.model].front_speed(np.asarray(step.nu), posture.phi)
        out = LawOutput(np.asarray(speed), np.asarray(step.omega), np.asarray(False))
    return out, step.plan, np.asarray(step.solve_time), np.asarray(step.fell_back)
