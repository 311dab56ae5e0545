"""A sweep case's row: its axis values and controller, and what the run did, worst over its
followers, by the definitions of ``metrics.json`` (:mod:`fwds_bringup.analysis.metrics`)
computed on the batch result in memory (no bag): equal to a ``fwds sim`` run's metrics, the
peak speed to the last bit or two (the bag's is read back from the odometry's velocity).

Columns: ``case``, ``controller``, each axis by its path, then ``converged`` (every
follower), ``convergence_time_s`` (the latest; null unless all converged),
``rms_position_error_m``, ``final_position_error_m``, ``max_abs_nu``, ``max_abs_omega``,
``saturation_time_s`` (each the largest over the followers), ``blown_up``, ``diverged`` (any),
``jam_events`` (all) and ``error`` (null, or why the case could not run: a row, never a lost
study). Nothing in a row depends on when or where it ran.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fwds_bringup.analysis.metrics import (
    convergence_index,
    held_time,
    last_finite,
    max_abs,
    rms,
)
from fwds_kinematics.batch import FollowerTrace, SimResult
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import RobotParams

OUTCOMES = ("converged", "convergence_time_s", "rms_position_error_m",
            "final_position_error_m", "max_abs_nu", "max_abs_omega", "saturation_time_s",
            "blown_up", "diverged", "jam_events", "error")
"""The columns after the case's own, in order."""


def follower_outcome(time: np.ndarray, trace: FollowerTrace, robot: RobotParams,
                     threshold: float) -> dict[str, Any]:
    """One follower's numbers (metrics.json's definitions)."""
    error = trace.position_error
    start = convergence_index(error, threshold)
    command = trace.car.command
    # The front point's speed, 0 when jammed, as the car's odometry says it.
    moving = np.asarray(MODELS[robot.model].front_speed(command.nu, trace.car.posture.phi))
    speed = np.where(trace.car.jammed, 0.0, moving)
    return {
        "converged": start is not None,
        "convergence_time_s": None if start is None else float(time[start]),
        "rms_position_error_m": rms(error),
        "final_position_error_m": last_finite(error),
        "max_abs_nu": max_abs(np.asarray(speed)),
        "max_abs_omega": max_abs(np.asarray(command.omega)),
        "saturation_time_s": held_time(time, trace.car.saturated & ~trace.diverged),
        "blown_up": bool(np.any(trace.blown_up)),
        "diverged": bool(np.any(trace.diverged)),
        "jam_events": int(np.count_nonzero(np.diff(trace.car.jammed.astype(np.int8)) > 0)
                          + int(trace.car.jammed[0])),
    }


def _largest(values: list[Any]) -> float | None:
    known = [v for v in values if v is not None]
    return max(known) if known else None


def outcome(result: SimResult, robots: list[RobotParams], threshold: float) -> dict[str, Any]:
    """The case's numbers, worst over its followers (see the module)."""
    # Times as a bag holds them (whole ns), so a row's times are metrics.json's to the bit.
    time = np.round(result.time * 1e9) / 1e9
    each = [follower_outcome(time, trace, robot, threshold)
            for trace, robot in zip(result.followers, robots, strict=True)]
    converged = all(e["converged"] for e in each)
    return {
        "converged": converged,
        "convergence_time_s": _largest([e["convergence_time_s"] for e in each])
        if converged else None,
        **{key: _largest([e[key] for e in each])
           for key in ("rms_position_error_m", "final_position_error_m", "max_abs_nu",
                       "max_abs_omega", "saturation_time_s")},
        "blown_up": any(e["blown_up"] for e in each),
        "diverged": any(e["diverged"] for e in each),
        "jam_events": sum(e["jam_events"] for e in each),
    }
