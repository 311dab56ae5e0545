"""The one place numba is imported: typed decorators with the options every kernel shares, and
the shared plain functions (:mod:`fwds_kinematics.both_engines`) made callable from kernels.

``cache=True`` writes each compiled kernel to ``__pycache__`` beside its module, so a second
process loads it instead of compiling; ``error_model="numpy"`` makes a division by zero give
inf or NaN as numpy does (the paper's law relies on it) instead of raising.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit, prange
from numba.extending import register_jitable

from fwds_kinematics import both_engines

F = TypeVar("F", bound=Callable[..., Any])


def kernel(function: F) -> F:
    """Compile ``function`` in nopython mode, cached on disk."""
    return cast(F, njit(cache=True, error_model="numpy")(function))


def parallel_kernel(function: F) -> F:
    """Like :func:`kernel`, with ``prange`` loops spread over the cores."""
    return cast(F, njit(cache=True, error_model="numpy", parallel=True)(function))


# The plain functions the numpy engine shares with the kernels and the laws written once:
# numba compiles them wherever compiled code calls them (registered here, on the compiled side,
# so that the numpy side imports no numba).
register_jitable(both_engines.square)

__all__ = ["kernel", "parallel_kernel", "prange"]
