"""Which batch simulator runs: the numpy reference (:func:`fwds_kinematics.batch.simulate`) or
the compiled kernels (:func:`fwds_kinematics.compiled.driver.simulate_compiled`).

Both take ``(formation, initial, timing)`` and return the same :class:`SimResult`, equal to
1e-12 on every shipped scenario (tested). numba is imported only when the compiled engine is
asked for. A formation the compiled engine cannot run falls back to numpy, and ``notice`` is
told why; it never gives a different answer. :func:`start` runs the simulation in a forked
process, so that numba's import and cache load (0.6-0.9 s, against 10 ms for the default
scenario's 40 s) overlap what the caller loads meanwhile.
"""

from __future__ import annotations

import enum
import multiprocessing
import threading
from collections.abc import Callable
from typing import cast

from fwds_kinematics.batch import Formation, InitialState, SimResult, Timing, simulate
from fwds_kinematics.link import Links


class Engine(enum.Enum):
    """A batch simulator."""

    NUMPY = "numpy"
    """The reference: the functions the nodes run, vectorised over arrays."""
    NUMBA = "numba"
    """The compiled kernels (:mod:`fwds_kinematics.compiled.loop`), cached on disk."""


DEFAULT_ENGINE = Engine.NUMBA
"""The faster one measured (README, "Performance")."""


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
    safe (another thread running) or not available."""
    if threading.active_count() > 1 or "fork" not in multiprocessing.get_all_start_methods():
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
