"""A sweep case's row: its axis values and controller, and what the run did, worst over its
followers, by the definitions of ``metrics.json`` (:mod:`fwds_bringup.analysis.metrics`)
computed on the batch result in memory (no bag): equal to a ``fwds sim`` run's metrics, the
peak speed to the last bit or two (the bag's is read back from the odometry's velocity).

Columns: ``case``, ``controller``, each axis by its path, then ``converged`` (every
follower), ``convergence_time_s`` (the latest; null unless all converged),
``rms_position_error_m``, ``final_position_error_m``, ``max_abs_nu``, ``max_abs_omega``,
``saturation_time_s`` (each the largest over the followers), ``blown_up``, ``diverged`` (any),
``jam_events`` (all); with an impaired posture link (null without), ``posture_lost`` (the
leader's postures no copy of which reached a follower, all), ``stale_time_s``,
``rms_slot_error_m`` and ``max_slot_error_m`` (the largest: metrics.json's ``link`` entry,
the slot error measured from where the leader really was, as the controller's own position
error is not under a link) and ``final_slot_error_m`` (its last sample); and ``error``
(null, or why the case could not run: a row, never a lost study). Nothing in a row depends
on when or where it ran.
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
from fwds_kinematics.follower import FollowerSpec
from fwds_kinematics.formation import slot_error
from fwds_kinematics.link import dropped
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import Posture, RobotParams

OUTCOMES = ("converged", "convergence_time_s", "rms_position_error_m",
            "final_position_error_m", "max_abs_nu", "max_abs_omega", "saturation_time_s",
            "blown_up", "diverged", "jam_events", "posture_lost", "stale_time_s",
            "rms_slot_error_m", "max_slot_error_m", "final_slot_error_m", "error")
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


def link_outcome(time: np.ndarray, index: int, follower: FollowerSpec, trace: FollowerTrace,
                 leader: Posture) -> dict[str, Any]:
    """Follower ``index``'s link numbers (metrics.json's ``link`` entry); None each without
    an impaired posture link."""
    link = trace.link
    if link is None:
        return {"posture_lost": None, "stale_time_s": None, "rms_slot_error_m": None,
                "max_slot_error_m": None, "final_slot_error_m": None}
    error = slot_error(trace.car.posture, leader, follower.slot)
    # The leader broadcasts at every sample; the link's draws replayed tell the messages it
    # dropped from those still on their way at the end (follower i's posture link: stream i).
    return {"posture_lost": sum(dropped(link.spec, time.tolist(), index)),
            "stale_time_s": held_time(time, link.stale),
            "rms_slot_error_m": rms(error), "max_slot_error_m": max_abs(error),
            "final_slot_error_m": last_finite(error)}


def _total(values: list[Any]) -> int | None:
    known = [v for v in values if v is not None]
    return sum(known) if known else None


def _largest(values: list[Any]) -> float | None:
    known = [v for v in values if v is not None]
    return max(known) if known else None


def outcome(result: SimResult, followers: tuple[FollowerSpec, ...], threshold: float
            ) -> dict[str, Any]:
    """The case's numbers, worst over its followers (see the module)."""
    # Times as a bag holds them (whole ns), so a row's times are metrics.json's to the bit.
    time = np.round(result.time * 1e9) / 1e9
    each = [{**follower_outcome(time, trace, spec.robot, threshold),
             **link_outcome(time, i, spec, trace, result.leader.posture)}
            for i, (trace, spec) in enumerate(zip(result.followers, followers, strict=True))]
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
        "posture_lost": _total([e["posture_lost"] for e in each]),
        **{key: _largest([e[key] for e in each])
           for key in ("stale_time_s", "rms_slot_error_m", "max_slot_error_m",
                       "final_slot_error_m")},
    }
