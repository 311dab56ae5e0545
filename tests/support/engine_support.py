"""The engines' promise (docs/architecture.md, "What the two engines promise") as the tests
check it: the compiled engine equals the numpy engine to ``FLOOR``, or to ``AMPLIFICATION``
times the case's own sensitivity to rounding where the closed loop amplifies it.

The sensitivity of a case is measured on the numpy engine alone: the same case once more with
every follower's initial posture one ulp away, and the largest change this makes to each
series. Two math libraries whose sine differs by an ulp disturb a run in the same way, once a
step instead of once, so a loop that grows one ulp to 1e-9 grows theirs alike, and a stable
loop keeps both under the floor.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping

import numpy as np

from fwds_kinematics.batch import InitialState
from fwds_kinematics.state import Posture

FLOOR = 1e-12
"""Agreement (absolute, in the series' units) every case keeps, amplifying or not."""

AMPLIFICATION = 100.0
"""How many times a case's one-ulp sensitivity the engines may differ by: their sines differ
by an ulp at many steps, not at one (measured: at most 0.12 times the sensitivity, with
numpy's AVX-512 dispatch; 0.015 with AVX2 or its baseline)."""


def bound(sensitivity: float) -> float:
    """The promised agreement of a series whose one-ulp sensitivity is ``sensitivity``."""
    return FLOOR + AMPLIFICATION * sensitivity


def nudged(posture: Posture) -> Posture:
    """``posture`` with every coordinate one ulp up."""
    return Posture.of(*(np.nextafter(np.asarray(v, dtype=np.float64), math.inf)
                        for v in (posture.x, posture.y, posture.theta, posture.phi)))


def nudged_followers(initial: InitialState) -> InitialState:
    """``initial`` with every follower's posture one ulp away; the leader's as it was."""
    return InitialState(initial.leader, tuple(nudged(p) for p in initial.followers))


def gap(a: np.ndarray, b: np.ndarray) -> float:
    """The largest elementwise difference of two arrays of one shape (NaN equal to NaN, NaN
    against a number infinite)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    both = np.isnan(x) & np.isnan(y)
    one = np.isnan(x) ^ np.isnan(y)
    if one.any():
        return math.inf
    with np.errstate(invalid="ignore"):
        gaps = np.where(both | (x == y), 0.0, np.abs(x - y))
    return float(np.max(gaps, initial=0.0))


def beyond_promise(expected: Mapping[str, np.ndarray], got: Mapping[str, np.ndarray],
                   sensitivity: Mapping[str, float]) -> dict[str, tuple[float, float]]:
    """The series of ``got`` farther from ``expected`` than promised, with (gap, bound); a
    series missing from either side or of another shape or dtype is infinitely far."""
    found: dict[str, tuple[float, float]] = {}
    for path, a in expected.items():
        b = got.get(path)
        allowed = bound(sensitivity.get(path, 0.0))
        if b is None or b.shape != a.shape or b.dtype != a.dtype:
            found[path] = (math.inf, allowed)
            continue
        distance = gap(a, b)
        if distance > allowed:
            found[path] = (distance, allowed)
    found.update({path: (math.inf, FLOOR) for path in got.keys() - expected.keys()})
    return found


def sensitivities(expected: Mapping[str, np.ndarray],
                  nudged_run: Mapping[str, np.ndarray]) -> dict[str, float]:
    """Per series, how far the nudged run went from the run (infinite where they part in
    NaNs: a latch one run hit and the other did not)."""
    return {path: gap(a, nudged_run[path]) for path, a in expected.items()}


STEP_INDEX = re.compile(r"^\[\d+\]")


def by_series(leaves: Mapping[str, float]) -> dict[str, np.ndarray]:
    """Leaves of a trace of steps (``[k].path``) gathered into one series per path."""
    gathered: dict[str, list[float]] = {}
    for path, value in leaves.items():
        gathered.setdefault(STEP_INDEX.sub("", path), []).append(value)
    return {path: np.asarray(values) for path, values in gathered.items()}
