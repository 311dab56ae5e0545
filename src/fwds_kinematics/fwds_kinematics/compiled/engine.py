"""Which batch simulator runs: the numpy reference (:func:`fwds_kinematics.batch.simulate`) or
the compiled kernels (:func:`fwds_kinematics.compiled.driver.simulate_compiled`).

Both take ``(formation, initial, timing)`` and return the same :class:`SimResult`, equal to
1e-12 on every shipped scenario (tested). numba is imported only when the compiled engine is
asked for. A formation the compiled engine cannot run falls back to numpy, and ``notice`` is
told why; it never gives a different answer.
"""

from __future__ import annotations

import enum
from collections.abc import Callable

from fwds_kinematics.batch import Formation, InitialState, SimResult, Timing, simulate


class Engine(enum.Enum):
    """A batch simulator."""

    NUMPY = "numpy"
    """The reference: the functions the nodes run, vectorised over arrays."""
    NUMBA = "numba"
    """The compiled kernels (:mod:`fwds_kinematics.compiled.loop`), cached on disk."""


DEFAULT_ENGINE = Engine.NUMBA
"""The faster one measured (README, "Performance")."""


def run(engine: Engine, formation: Formation, initial: InitialState, timing: Timing,
        notice: Callable[[str], None] | None = None) -> SimResult:
    """Simulate on ``engine``; where the compiled engine refuses, on numpy, telling ``notice``."""
    if engine is Engine.NUMPY:
        return simulate(formation, initial, timing)
    from fwds_kinematics.compiled.driver import NotCompiledError, simulate_compiled

    try:
        return simulate_compiled(formation, initial, timing)
    except NotCompiledError as refusal:
        if notice is not None:
            notice(f"the numba engine cannot run this ({refusal}); running on numpy")
        return simulate(formation, initial, timing)
