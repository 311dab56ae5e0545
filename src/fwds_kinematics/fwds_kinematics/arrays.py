"""Array types used by every numeric function: float64 (and bool, int64) ndarrays of any shape.

Every kinematic function is written once for arrays, so the same code steps one robot (shape
``()``) or thousands of scenarios at once (shape ``(B,)`` or ``(F, B)``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]


def as_array(value: float | FloatArray) -> FloatArray:
    """Return ``value`` as a float64 array without copying arrays that already are."""
    return np.asarray(value, dtype=np.float64)
