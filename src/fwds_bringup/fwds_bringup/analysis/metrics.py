"""A run's metrics (DIR/metrics.json), computed from its
:class:`~fwds_bringup.analysis.series.RunData`.

The schema is :class:`~fwds_bringup.analysis.metrics_model.Metrics` (a TypedDict per object,
each key documented with its unit) and, as JSON Schema, docs/metrics.schema.json; times in s
from the start of sim time, lengths in m.

A flag's time is the sum of the intervals that start at a sample where it is true (the value
holds until the next sample).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import SupportsFloat, cast

import numpy as np

from fwds_bringup.analysis.metrics_model import (
    CommandLinkMetrics,
    FollowerMetrics,
    InputMetrics,
    LatencyMetrics,
    LinkMetrics,
    Metrics,
    PublisherRecord,
    RealtimeMetrics,
)
from fwds_bringup.analysis.series import ControllerSeries, LinkSeries, RobotSeries, RunData
from fwds_kinematics.arrays import BoolArray, FloatArray, IntArray
from fwds_kinematics.formation import Slot, target_point
from fwds_kinematics.state import Posture
from fwds_sim.wire.contract import Mode

DEFAULT_THRESHOLD = 0.05
"""Convergence threshold on the position error (m): 5 cm (DESIGN.md)."""


def convergence_threshold(run: RunData) -> float:
    """The convergence threshold (m) of the scenario the bag carries, else
    :data:`DEFAULT_THRESHOLD` (a bag cut short, or one from another tool, carries none)."""
    scenario = run.scenario
    return DEFAULT_THRESHOLD if scenario is None else scenario.convergence_threshold


def finite(value: SupportsFloat) -> float | None:
    """A finite float, or None (JSON has no NaN)."""
    number = float(value)
    return number if math.isfinite(number) else None


def max_abs(values: FloatArray) -> float | None:
    """The largest magnitude in ``values`` (None: empty, or not finite)."""
    return finite(np.max(np.abs(values))) if values.size else None


def rms(values: FloatArray) -> float | None:
    """The root mean square of ``values`` (None: empty, or not finite)."""
    return finite(np.sqrt(np.mean(values**2))) if values.size else None


def held_time(time: FloatArray, flag: BoolArray) -> float:
    """Time (s) with ``flag`` true, each sample's value held until the next sample."""
    return float(np.sum(np.diff(time)[flag[:-1]]))


def longest_held(time: FloatArray, flag: BoolArray) -> float:
    """The longest stretch (s) of ``flag`` true, each sample's value held until the next."""
    longest = run = 0.0
    for step, on in zip(np.diff(time), flag[:-1], strict=True):
        run = run + float(step) if on else 0.0
        longest = max(longest, run)
    return longest


def first_time(time: FloatArray, flag: BoolArray) -> float | None:
    """The time of the first sample with ``flag`` true (None: never)."""
    hits = np.flatnonzero(flag)
    return float(time[hits[0]]) if hits.size else None


def convergence_index(error: FloatArray, threshold: float) -> int | None:
    """The first sample from which ``error`` stays below ``threshold`` to the end, or None.

    A non-finite error counts as above the threshold.
    """
    above = np.flatnonzero(~(error < threshold))
    if not above.size:
        return 0 if error.size else None
    last = int(above[-1])
    return last + 1 if last + 1 < error.size else None


def driving_stuck(robot: RobotSeries) -> BoolArray:
    """At each odometry sample: the car holds a drive (joint states) yet does not move, which
    is how a car jams (conventional_model.jammed: drive with the wheel turned past the jam
    angle; the car then stops) and how a bag shows it at every step, not only at each car
    status. Where the held rate is unknown (NaN) the car is not counted as stuck."""
    return np.asarray((np.abs(robot.wheel_rate) > 0.0) & (robot.speed == 0.0))


def posture_ages(c: ControllerSeries, link: LinkSeries) -> FloatArray:
    """At each controller sample, how old (s) the newest valid posture delivered by then was
    (a copy logged at the sample's stamp counts: it is what that sample answered); NaN before
    the first."""
    arrival, stamp = link.arrival[link.valid], link.stamp[link.valid]
    newest = np.maximum.accumulate(stamp) if stamp.size else stamp
    index = np.searchsorted(arrival, c.time, side="right") - 1
    ages = np.full(c.time.shape, np.nan)
    seen = index >= 0
    ages[seen] = c.time[seen] - newest[index[seen]]
    return ages


def slot_errors(follower: RobotSeries, leader: RobotSeries, slot: Slot) -> FloatArray:
    """At each of the follower's odometry stamps, its distance (m) from its eq. (11) slot of
    where the leader really is (the leader's odometry, interpolated to the stamp)."""
    at = follower.time
    where = Posture(np.interp(at, leader.time, leader.x), np.interp(at, leader.time, leader.y),
                    np.interp(at, leader.time, leader.theta), np.zeros_like(at))
    x, y = target_point(where, slot)
    return np.asarray(np.hypot(follower.x - x, follower.y - y))


def _spread(values: FloatArray) -> tuple[float | None, float | None, float | None]:
    """``values``' median, 99th percentile and largest; None each if there are none."""
    if not values.size:
        return None, None, None
    p50, p99, most = (finite(v) for v in np.percentile(values, [50.0, 99.0, 100.0]))
    return p50, p99, most


def _stale(c: ControllerSeries) -> BoolArray:
    """At each controller sample: on stale input (slowing to a stop)."""
    return np.array([m == Mode.STALE_INPUT for m in c.mode], dtype=np.bool_)


def link_metrics(c: ControllerSeries, link: LinkSeries,
                 slot_error: FloatArray | None = None) -> LinkMetrics:
    """A follower's ``link`` entry: what its link did to the leader's postures, from both
    sides of the bag, how old and how stale its inputs were, and (given ``slot_error``, from
    :func:`slot_errors`) how far it was from where it should have been."""
    sent, delivered, lost, duplicated, reordered, rejected = _stream_counts(link)
    ages = posture_ages(c, link)
    p50, p99, most = _spread(ages[~np.isnan(ages)])
    return {
        "sent": sent,
        "delivered": delivered,
        "lost": lost,
        "duplicated": duplicated,
        "reordered": reordered,
        "rejected": rejected,
        "posture_age_p50_s": p50,
        "posture_age_p99_s": p99,
        "posture_age_max_s": most,
        "stale_time_s": held_time(c.time, _stale(c)),
        "rms_slot_error_m": None if slot_error is None else rms(slot_error),
        "max_slot_error_m": None if slot_error is None else max_abs(slot_error),
    }


def input_metrics(c: ControllerSeries) -> InputMetrics:
    """A follower's ``input`` entry, from its controller's own reports."""
    p50, p99, most = _spread(c.posture_age[np.isfinite(c.posture_age)])
    stale = _stale(c)
    return {"posture_age_p50_s": p50, "posture_age_p99_s": p99, "posture_age_max_s": most,
            "stale_time_s": held_time(c.time, stale),
            "longest_stale_s": longest_held(c.time, stale)}


def _stream_counts(link: LinkSeries) -> tuple[int, int, int, int, int, int]:
    """A link's sent, delivered, lost, duplicated, reordered and rejected, from both sides."""
    unique = np.unique(link.stamp)
    before = np.maximum.accumulate(link.stamp)[:-1]
    return (int(link.sent.size), int(link.stamp.size),
            int(np.setdiff1d(link.sent, unique).size), int(link.stamp.size - unique.size),
            int(np.count_nonzero(link.stamp[1:] < before)), int(np.count_nonzero(~link.valid)))


def command_link_metrics(link: LinkSeries) -> CommandLinkMetrics:
    """A follower's ``command_link`` entry: what its command link did to its controller's
    commands, and how long a valid copy took to arrive."""
    sent, delivered, lost, duplicated, reordered, rejected = _stream_counts(link)
    p50, p99, most = _spread((link.arrival - link.stamp)[link.valid])
    return {"sent": sent, "delivered": delivered, "lost": lost, "duplicated": duplicated,
            "reordered": reordered, "rejected": rejected, "delay_p50_s": p50,
            "delay_p99_s": p99, "delay_max_s": most}


def _follower(c: ControllerSeries, robot: RobotSeries, threshold: float,
              link: LinkSeries | None, slot_error: FloatArray | None,
              command_link: LinkSeries | None = None) -> FollowerMetrics:
    start = convergence_index(c.position_error, threshold)
    settled = slice(start, None) if start is not None else slice(0, 0)
    car = robot.car
    entry: FollowerMetrics = {
        "converged": start is not None,
        "convergence_time_s": None if start is None else float(c.time[start]),
        "rms_position_error_m": rms(c.position_error),
        "rms_position_error_after_convergence_m": rms(c.position_error[settled]),
        "final_position_error_m": finite(c.position_error[-1]),
        "max_abs_nu": max_abs(robot.speed),
        "max_abs_omega": max_abs(robot.cmd_omega),
        "max_abs_phi_deg": max_abs(np.rad2deg(robot.phi)),
        "max_abs_heading_error_after_convergence_deg": max_abs(
            np.rad2deg(c.heading_error[settled])),
        "final_heading_error_deg": finite(np.rad2deg(c.heading_error[-1])),
        "frame_switches": int(c.frame_switches[-1]),
        # Stopped by the guard the command is zero: the limits' flag is of the raw command.
        "saturation_time_s": held_time(c.time, c.saturated & ~c.diverged),
        "guarded_samples": int(np.count_nonzero(c.guarded)),
        "blown_up": bool(np.any(c.blown_up)),
        "first_blow_up_time_s": first_time(c.time, c.blown_up),
        "jam_events": int(car.jam_events[-1]) if car.time.size else None,
        "jammed_time_s": held_time(robot.time, driving_stuck(robot)) if car.time.size
        else None,
        "diverged": bool(np.any(c.diverged)),
        "diverged_time_s": first_time(c.time, c.diverged),
        "input": input_metrics(c),
    }
    if link is not None:
        entry["link"] = link_metrics(c, link, slot_error)
    if command_link is not None:
        entry["command_link"] = command_link_metrics(command_link)
    return entry


def latency_metrics(latencies_ns: Sequence[int] | IntArray, deadline: float | None
                    ) -> RealtimeMetrics:
    """metrics.json's ``latency`` (p50, p99, max in ms, sample count, the deadline in ms) and
    ``missed_deadlines``: commands whose latency exceeded ``deadline`` (s; None: unknown)."""
    values = np.asarray(latencies_ns, dtype=np.float64) / 1e6
    p50, p99, top = ((float(v) for v in np.percentile(values, [50.0, 99.0, 100.0]))
                     if values.size else (None, None, None))
    latency: LatencyMetrics = {"p50_ms": p50, "p99_ms": p99, "max_ms": top,
                               "samples": int(values.size),
                               "deadline_ms": None if deadline is None else deadline * 1e3}
    return {"latency": latency,
            "missed_deadlines": None if deadline is None else int(
                np.count_nonzero(values > deadline * 1e3))}


def compute_metrics(run: RunData, threshold: float = DEFAULT_THRESHOLD) -> Metrics:
    """The run's metrics (:class:`~fwds_bringup.analysis.metrics_model.Metrics`); ``threshold``
    in m."""
    slots = {} if run.scenario is None else {
        f.name: f.slot for f in run.scenario.formation.followers}
    followers = {name: _follower(
        series, run.robots[name], threshold, run.links.get(name),
        slot_errors(run.robots[name], run.robots[run.leader], slots[name])
        if name in slots and name in run.links else None, run.command_links.get(name))
        for name, series in run.followers.items()}
    leader_time = run.robots[run.leader].time
    metrics: Metrics = {
        "scenario": run.scenario_name,
        "duration_s": float(leader_time[-1] - leader_time[0]),
        "samples": int(leader_time.size),
        "threshold_m": float(threshold),
        "all_converged": all(entry["converged"] for entry in followers.values()),
        "any_diverged": any(entry["diverged"] for entry in followers.values()),
        "followers": followers,
    }
    if run.command_delays_ns is not None:
        scenario = run.scenario
        deadline = None if scenario is None else 1.0 / scenario.rates.controller_hz
        realtime = latency_metrics(run.command_delays_ns, deadline)
        # After the closed keys, in this order: metrics.json's key order.
        metrics["latency"] = realtime["latency"]
        metrics["missed_deadlines"] = realtime["missed_deadlines"]
    if run.recorder_dropouts is not None:
        metrics["recorder_dropouts"] = run.recorder_dropouts
    if run.publishers:
        metrics["publishers"] = [cast(PublisherRecord, dict(note)) for note in run.publishers]
        metrics["unexpected_publishers"] = sum(not note.get("expected")
                                               for note in run.publishers)
    return metrics


def write_metrics(metrics: Metrics, path: Path) -> None:
    """Write ``metrics`` as JSON to ``path`` (parents created); refuses NaN and infinities."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
