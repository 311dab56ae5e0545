"""Which batch simulator runs, and which step functions a node calls: the numpy reference
(:func:`fwds_kinematics.batch.simulate`) or the compiled kernels
(:func:`fwds_kinematics.compiled.driver.simulate_compiled`).

Both take ``(formation, initial, timing)`` and return the same :class:`SimResult`, equal to
1e-12 on every shipped scenario (tested). numba is imported only when the compiled engine is
asked for. A formation the compiled engine cannot run falls back to numpy, and ``notice`` is
told why; it never gives a different answer. :func:`start` runs the simulation in a forked
process, so that numba's import and cache load (0.6-0.9 s, against 10 ms for the default
scenario's 40 s) overlap what the caller loads meanwhile. :func:`stepper` gives a node one
robot's step functions on either engine.
"""

from __future__ import annotations

import enum
import multiprocessing
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, cast

from fwds_kinematics import follower, integrate, prediction
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.batch import Formation, InitialState, SimResult, Timing, simulate
from fwds_kinematics.follower import ControllerSpec, FollowerMemory, FollowerReport, FollowerSpec
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.integrate import CarStep, Saturated
from fwds_kinematics.link import Links
from fwds_kinematics.safety import Surroundings
from fwds_kinematics.state import DriveInput, Limits, Posture, RobotParams


class Engine(enum.Enum):
    """A batch simulator."""

    NUMPY = "numpy"
    """The reference: the functions the nodes run, vectorised over arrays."""
    NUMBA = "numba"
    """The compiled kernels (:mod:`fwds_kinematics.compiled.loop`), cached on disk."""


DEFAULT_ENGINE = Engine.NUMBA
"""The faster one measured (docs/performance.md, "The batch simulator")."""


def run(engine: Engine, formation: Formation, initial: InitialState, timing: Timing,
        notice: Callable[[str], None] | None = None,
        links: Links | None = None) -> SimResult:
    """Simulate on ``engine`` (with the followers' posture ``links``; perfect without); where
    the compiled engine refuses, on numpy, telling ``notice``."""
    if engine is Engine.NUMPY:
        return simulate(formation, initial, timing, links)
    impaired = [] if links is None else links.impaired
    if impaired:
        if notice is not None:
            notice(f"the numba engine has no link model (impaired links: "
                   f"{', '.join(impaired)}); running on numpy")
        return simulate(formation, initial, timing, links)
    from fwds_kinematics.compiled.driver import NotCompiledError, simulate_compiled

    try:
        return simulate_compiled(formation, initial, timing)
    except NotCompiledError as refusal:
        if notice is not None:
            notice(f"the numba engine cannot run this ({refusal}); running on numpy")
        return simulate(formation, initial, timing)


class SimulationProcessError(RuntimeError):
    """The process :func:`start` forked ended without sending a result (killed, say)."""


def start(engine: Engine, formation: Formation, initial: InitialState, timing: Timing,
          notice: Callable[[str], None] | None = None,
          links: Links | None = None) -> Callable[[], SimResult]:
    """:func:`run` in a forked process, started now; returns the call that waits for its
    result (raising what the simulation raised). Runs in this process where forking is not
    safe (another thread running) or not available, or where the compiled engine is already
    loaded (nothing to overlap: a warm daemon's worker)."""
    if (threading.active_count() > 1 or "fork" not in multiprocessing.get_all_start_methods()
            or (engine is Engine.NUMBA and "numba" in sys.modules)):
        result = run(engine, formation, initial, timing, notice, links)
        return lambda: result
    context = multiprocessing.get_context("fork")
    receive, send = context.Pipe(duplex=False)

    def simulate_and_send() -> None:  # in the child: inherited with the fork, never pickled
        told: list[str] = []  # handed to ``notice`` in the parent, where its output goes
        try:
            outcome: tuple[bool, object, list[str]] = (
                True, run(engine, formation, initial, timing, told.append, links), told)
        except Exception as error:  # handed to the parent, which raises it
            outcome = (False, error, told)
        send.send(outcome)

    child = context.Process(target=simulate_and_send, name="fwds-simulation", daemon=True)
    child.start()
    send.close()

    def wait() -> SimResult:
        try:
            ok, value, told = receive.recv()
        except EOFError:
            child.join()
            msg = f"the simulation process ended without a result (exit code {child.exitcode})"
            raise SimulationProcessError(msg) from None
        finally:
            receive.close()
        child.join()
        if notice is not None:
            for message in told:
                notice(message)
        if not ok:
            raise cast(Exception, value)
        return cast(SimResult, value)

    return wait


class ControlStep(Protocol):
    """:func:`fwds_kinematics.follower.control`'s signature."""

    def __call__(self, spec: FollowerSpec, memory: FollowerMemory, leader: LeaderMotion,
                 posture: Posture, dt: float, divergence_distance: float = ...,
                 around: Surroundings | None = ..., budget: float | None = ...
                 ) -> tuple[DriveInput, FollowerMemory, FollowerReport]: ...


@dataclass(frozen=True)
class Stepper:
    """One robot's step functions, as a node calls them: the car's :func:`~fwds_kinematics.
    integrate.advance` and :func:`~fwds_kinematics.integrate.saturate`, a follower's
    :func:`~fwds_kinematics.follower.start`, :func:`~fwds_kinematics.follower.control` and
    its prediction of the leader (:func:`~fwds_kinematics.prediction.predict`)."""

    engine: Engine
    advance: Callable[[RobotParams, Posture, DriveInput, float], CarStep]
    saturate: Callable[[DriveInput, FloatArray, Limits, float], Saturated]
    start: Callable[[FollowerSpec, LeaderMotion, Posture], FollowerMemory]
    control: ControlStep
    predict: Callable[[LeaderMotion, float, float], LeaderMotion]


NUMPY_STEPPER = Stepper(Engine.NUMPY, integrate.advance, integrate.saturate, follower.start,
                        follower.control, prediction.predict)


def stepper(engine: Engine, robot: RobotParams, controller: ControllerSpec | None = None,
            notice: Callable[[str], None] | None = None) -> Stepper:
    """The step functions of ``robot`` (with ``controller``, a follower's) on ``engine``;
    where the compiled kernels do not cover them, numpy's, telling ``notice`` why."""
    if engine is Engine.NUMPY:
        return NUMPY_STEPPER
    from fwds_kinematics.compiled import stepper as compiled
    from fwds_kinematics.compiled.driver import NotCompiledError

    try:
        compiled.prepare(robot, controller)
    except NotCompiledError as refusal:
        if notice is not None:
            notice(f"the numba engine cannot run this ({refusal}); stepping on numpy")
        return NUMPY_STEPPER
    return Stepper(Engine.NUMBA, compiled.advance, compiled.saturate, compiled.start,
                   compiled.control, compiled.predict)
