"""What a function written once for both engines needs: the type of its numbers and a square
that rounds as numpy does.

Such a function (each law's ``law`` in :mod:`fwds_kinematics.controllers`) uses only numpy's
functions and arithmetic: the numpy engine calls it on float64 arrays, and the compiled engine
has numba compile the same function for floats (:mod:`fwds_kinematics.compiled.laws`).
"""

from __future__ import annotations

from typing import Any

Real = Any
"""A float64 array (the numpy engine) or a float (the compiled one, under numba)."""


def square(value: Real, two: float, scalar: bool) -> Real:
    """``value**2`` as numpy rounds it: numpy squares an array by a product, but a numpy
    scalar (one scenario's numbers) through libm's ``pow``, which differs in the last bit now
    and then. ``two`` is 2.0 passed at run time, so that numba cannot fold the ``pow`` into a
    product; ``scalar`` says which of the two this is."""
    if scalar:
        return value**two
    return value * value
