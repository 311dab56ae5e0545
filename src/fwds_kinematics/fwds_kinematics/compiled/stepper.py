"""One robot's step on the compiled kernels, for the nodes: :func:`advance`, :func:`saturate`,
:func:`start`, :func:`control` and :func:`predict` take and return what their numpy
counterparts (:mod:`fwds_kinematics.integrate`, :mod:`fwds_kinematics.follower`,
:mod:`fwds_kinematics.prediction`) do, for one robot
(scalar fields), and run the kernels the compiled batch loop runs
(:func:`fwds_kinematics.compiled.loop.follower_control`, ``kinematics.advance``), so that a
node on them answers as the compiled batch simulator does: equal to the numpy path to 1e-12
(tested), several times faster per step.

Importing this module imports numba (and loads or compiles the kernels); the nodes import it
only when asked for the compiled engine (:func:`fwds_kinematics.compiled.engine.stepper`).
"""

from __future__ import annotations

import functools

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.compiled import kinematics, loop
from fwds_kinematics.compiled.driver import MODEL_CODES, car_row, follower_row
from fwds_kinematics.follower import ControllerSpec, FollowerMemory, FollowerReport, FollowerSpec
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.integrate import CarStep, Saturated
from fwds_kinematics.prediction import prediction_steps
from fwds_kinematics.reference import Feasibility, TrailerState
from fwds_kinematics.safety import Surroundings
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams

_TWO = 2.0
"""``two`` of the kernels, passed at run time (:func:`fwds_kinematics.both_engines.square`)."""
_SCALAR = True
"""A node's fields are scalars, which numpy squares through ``pow``
(:func:`fwds_kinematics.both_engines.square`)."""


@functools.cache
def _car(robot: RobotParams) -> FloatArray:
    return np.array(car_row(robot), dtype=np.float64)


@functools.cache
def _limits(limits: Limits) -> FloatArray:
    # saturate reads only the limits of its car row: any model and wheelbase will do
    return _car(RobotParams(ModelKind.FWDS, 1.0, limits=limits))


@functools.cache
def _follower(robot: RobotParams, controller: ControllerSpec) -> FloatArray:
    return np.array(follower_row(robot, controller), dtype=np.float64)


def prepare(robot: RobotParams, controller: ControllerSpec | None = None) -> None:
    """Raise :class:`NotCompiledError` if this car (and controller) is not compiled; else load
    its kernels now, by one step from rest: their first call loads them from the disk cache
    (or compiles them), which a realtime node must not pay on its first tick."""
    _car(robot)
    if controller is not None:
        _follower(robot, controller)
    rest, still = Posture(*(_float(0.0),) * 4), DriveInput(_float(0.0), _float(0.0))
    advance(robot, rest, still, 0.01)
    saturate(still, rest.phi, robot.limits, 0.01)
    if controller is not None:
        spec = FollowerSpec("warm-up", robot, Slot(1.0, 0.0), controller)
        motion = LeaderMotion(rest, _float(1.0), _float(0.0), robot.wheelbase, robot.model)
        control(spec, start(spec, motion, rest), motion, rest, 0.01)
        predict(motion, 0.01, 0.01)


def _bool(value: bool) -> BoolArray:
    return np.asarray(value, dtype=np.bool_)


def _float(value: float) -> FloatArray:
    return np.asarray(value, dtype=np.float64)


def advance(robot: RobotParams, posture: Posture, command: DriveInput, dt: float) -> CarStep:
    """:func:`fwds_kinematics.integrate.advance` of one car."""
    x, y, theta, phi, nu, omega, cut, jam = kinematics.advance(
        _car(robot), float(posture.x), float(posture.y), float(posture.theta),
        float(posture.phi), float(command.nu), float(command.omega), dt)
    return CarStep(Posture(_float(x), _float(y), _float(theta), _float(phi)),
                   DriveInput(_float(nu), _float(omega)), _bool(cut), _bool(jam))


def saturate(command: DriveInput, phi: FloatArray, limits: Limits, dt: float) -> Saturated:
    """:func:`fwds_kinematics.integrate.saturate` of one command."""
    nu, omega, cut = kinematics.saturate(float(command.nu), float(command.omega), float(phi),
                                         _limits(limits), dt)
    return Saturated(DriveInput(_float(nu), _float(omega)), _bool(cut))


def predict(leader: LeaderMotion, age: float, dt: float) -> LeaderMotion:
    """:func:`fwds_kinematics.prediction.predict` of one leader."""
    if not age > 0.0:
        return leader
    p = leader.posture
    x, y, theta, phi, speed = kinematics.predict(
        _car(RobotParams(leader.model, leader.wheelbase)), float(p.x), float(p.y),
        float(p.theta), float(p.phi), float(leader.speed), float(leader.omega), age,
        prediction_steps(age, dt))
    return LeaderMotion(Posture(_float(x), _float(y), _float(theta), _float(phi)),
                        _float(speed), leader.omega, leader.wheelbase, leader.model)


def _leader(leader: LeaderMotion) -> tuple[float, float, float, float, float, float, float,
                                           float]:
    p = leader.posture
    return (float(p.x), float(p.y), float(p.theta), float(p.phi), float(leader.speed),
            float(leader.omega), leader.wheelbase, float(MODEL_CODES[leader.model]))


def _slot(slot: Slot) -> FloatArray:
    return np.array((float(slot.distance), float(slot.bearing), float(slot.distance_rate),
                     float(slot.bearing_rate)))


def start(spec: FollowerSpec, leader: LeaderMotion, posture: Posture) -> FollowerMemory:
    """:func:`fwds_kinematics.follower.start` of one follower."""
    _, _, lth, lph, lspeed, lomega, ld, lmodel = _leader(leader)
    theta_d, psi_d, beta = loop.follower_start(
        _follower(spec.robot, spec.controller), _slot(spec.slot), lth, lph, lspeed, lomega, ld,
        lmodel, float(posture.theta), _TWO, _SCALAR)
    return FollowerMemory(TrailerState(_float(theta_d), _float(psi_d)), _float(beta),
                          _float(0.0), _bool(False))


def control(
    spec: FollowerSpec, memory: FollowerMemory, leader: LeaderMotion, posture: Posture,
    dt: float, divergence_distance: float = float("inf"), around: Surroundings | None = None,
    budget: float | None = None,
) -> tuple[DriveInput, FollowerMemory, FollowerReport]:
    """:func:`fwds_kinematics.follower.control` of one follower (a closed-form law: the
    compiled kernels run no planner, so ``around`` and ``budget`` are never looked at)."""
    (nu, omega, theta_d, psi_d, beta, switched, diverged, limited, rx, ry, rth, rph, error,
     heading, guarded, blown_up, not_finite, inside, beyond, stalled) = loop.follower_control(
        _follower(spec.robot, spec.controller), _slot(spec.slot), *_leader(leader),
        float(posture.x), float(posture.y),
        float(posture.theta), float(posture.phi), float(memory.trailer.theta_d),
        float(memory.trailer.psi_d), float(memory.beta), bool(memory.diverged), dt,
        divergence_distance, _TWO, _SCALAR)
    report = FollowerReport(
        reference=Posture(_float(rx), _float(ry), _float(rth), _float(rph)),
        position_error=_float(error),
        heading_error=_float(heading),
        frame_switched=_bool(switched),
        guarded=_bool(guarded),
        saturated=_bool(limited),
        feasibility=Feasibility(_bool(inside), _bool(beyond), _bool(stalled)),
        blown_up=_bool(blown_up),
        not_finite=_bool(not_finite),
    )
    next_memory = FollowerMemory(TrailerState(_float(theta_d), _float(psi_d)), _float(beta),
                                 _float(float(memory.frame_switches) + switched), _bool(diverged))
    return DriveInput(_float(nu), _float(omega)), next_memory, report
