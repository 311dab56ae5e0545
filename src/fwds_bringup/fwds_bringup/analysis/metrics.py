"""A run's metrics (DIR/metrics.json), computed from its
:class:`~fwds_bringup.analysis.series.RunData`.

The schema is :class:`~fwds_bringup.analysis.metrics_model.Metrics` (a TypedDict per object,
each key documented with its unit) and, as JSON Schema, docs/metrics.schema.json; times in s
from the start of sim time, lengths in m.

A flag's time is the sum of the intervals that start at a sample where it is true (the value
holds until the next sample). A statistic of a series is taken over its finite samples; each
follower's ``non_finite`` counts the others, by topic, field and why.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import SupportsFloat, cast

import numpy as np

from fwds_bringup.analysis.metrics_model import (
    CommandLinkMetrics,
    EventFollowerMetrics,
    EventMetrics,
    FollowerMetrics,
    InputMetrics,
    LatencyMetrics,
    LinkMetrics,
    Metrics,
    NonFiniteRecord,
    PlannerMetrics,
    PublisherRecord,
    RealtimeMetrics,
)
from fwds_bringup.analysis.separation import separation_metrics
from fwds_bringup.analysis.series import ControllerSeries, LinkSeries, RobotSeries, RunData
from fwds_kinematics.arrays import BoolArray, FloatArray, IntArray
from fwds_kinematics.formation import Slot, slot_error
from fwds_kinematics.link import COMMAND_STREAMS, LinkSpec, dropped
from fwds_kinematics.state import Posture
from fwds_sim.wire.contract import (
    ControllerKey,
    Mode,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)

DEFAULT_THRESHOLD = 0.05
"""Convergence threshold on the position error (m): 5 cm, a scenario's default."""


def convergence_threshold(run: RunData) -> float:
    """The convergence threshold (m) of the scenario the bag carries, else
    :data:`DEFAULT_THRESHOLD` (a bag cut short, or one from another tool, carries none)."""
    scenario = run.scenario
    return DEFAULT_THRESHOLD if scenario is None else scenario.convergence_threshold


def finite(value: SupportsFloat) -> float | None:
    """A finite float, or None (JSON has no NaN)."""
    number = float(value)
    return number if math.isfinite(number) else None


def _finite_samples(values: FloatArray) -> FloatArray:
    return values[np.isfinite(values)]


def max_abs(values: FloatArray) -> float | None:
    """The largest magnitude of the finite ``values`` (None: there are none)."""
    kept = _finite_samples(values)
    return float(np.max(np.abs(kept))) if kept.size else None


def rms(values: FloatArray) -> float | None:
    """The root mean square of the finite ``values`` (None: there are none)."""
    kept = _finite_samples(values)
    return finite(np.sqrt(np.mean(kept**2))) if kept.size else None


def last_finite(values: FloatArray) -> float | None:
    """The last finite sample of ``values`` (None: there is none)."""
    kept = _finite_samples(values)
    return float(kept[-1]) if kept.size else None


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
    """The first sample from which ``error`` stays below ``threshold`` to the end, or None;
    samples that are not finite are passed over (no error measured: they neither break nor
    make convergence), and one that starts the stretch is not its first."""
    measured = np.flatnonzero(np.isfinite(error))
    if not measured.size:
        return None
    above = np.flatnonzero(~(error[measured] < threshold))
    if not above.size:
        return int(measured[0])
    last = int(above[-1])
    return int(measured[last + 1]) if last + 1 < measured.size else None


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
    return slot_error(Posture(follower.x, follower.y, follower.theta, follower.phi), where, slot)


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
                 slot_error: FloatArray | None = None,
                 model: LinkModel | None = None) -> LinkMetrics:
    """A follower's ``link`` entry: what its link did to the leader's postures, from both
    sides of the bag (``model`` tells the copies in flight at the end from the lost), how old
    and how stale its inputs were, and (given ``slot_error``, from :func:`slot_errors`) how
    far it was from where it should have been."""
    sent, delivered, lost, in_flight, duplicated, reordered, rejected = _stream_counts(
        link, model)
    ages = posture_ages(c, link)
    p50, p99, most = _spread(ages[~np.isnan(ages)])
    return {
        "sent": sent,
        "delivered": delivered,
        "lost": lost,
        "in_flight": in_flight,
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


def planner_metrics(c: ControllerSeries) -> PlannerMetrics | None:
    """A follower's ``planner`` entry, if it ran the mpc law (solved at some sample)."""
    solved = c.solve_time[np.isfinite(c.solve_time)]
    if not solved.size:
        return None
    p50, p99, most = _spread(solved)
    return {"solves": int(solved.size), "solve_time_p50_s": p50, "solve_time_p99_s": p99,
            "solve_time_max_s": most, "fallbacks": int(c.fallbacks[-1])}


def input_metrics(c: ControllerSeries) -> InputMetrics:
    """A follower's ``input`` entry, from its controller's own reports."""
    p50, p99, most = _spread(c.posture_age[np.isfinite(c.posture_age)])
    stale = _stale(c)
    return {"posture_age_p50_s": p50, "posture_age_p99_s": p99, "posture_age_max_s": most,
            "stale_time_s": held_time(c.time, stale),
            "longest_stale_s": longest_held(c.time, stale)}


@dataclass(frozen=True)
class LinkModel:
    """The model behind one of the run's links: its spec and stream (the link model's)."""

    spec: LinkSpec
    stream: int


def dropped_by_link(link: LinkSeries, model: LinkModel) -> BoolArray:
    """At each message sent: whether the link dropped it, every copy (the link model replayed
    on the sent stamps: its draws are keyed by message, so the replay is the link's own)."""
    return np.array(dropped(model.spec, link.sent.tolist(), model.stream), dtype=np.bool_)


def _stream_counts(link: LinkSeries, model: LinkModel | None
                   ) -> tuple[int, int, int, int, int, int, int]:
    """A link's sent, delivered, lost, in flight at the end, duplicated, reordered and
    rejected, from both sides: of the messages no copy of which is in the bag, those its
    ``model`` dropped are lost, the others were still on their way (without the model, all
    are lost)."""
    unique = np.unique(link.stamp)
    before = np.maximum.accumulate(link.stamp)[:-1]
    missing = ~np.isin(link.sent, unique)
    lost = missing if model is None else missing & dropped_by_link(link, model)
    return (int(link.sent.size), int(link.stamp.size),
            int(np.count_nonzero(lost)), int(np.count_nonzero(missing & ~lost)),
            int(link.stamp.size - unique.size),
            int(np.count_nonzero(link.stamp[1:] < before)), int(np.count_nonzero(~link.valid)))


def command_link_metrics(link: LinkSeries, model: LinkModel | None = None
                         ) -> CommandLinkMetrics:
    """A follower's ``command_link`` entry: what its command link did to its controller's
    commands, and how long a valid copy took to arrive."""
    sent, delivered, lost, in_flight, duplicated, reordered, rejected = _stream_counts(
        link, model)
    p50, p99, most = _spread((link.arrival - link.stamp)[link.valid])
    return {"sent": sent, "delivered": delivered, "lost": lost, "in_flight": in_flight,
            "duplicated": duplicated,
            "reordered": reordered, "rejected": rejected, "delay_p50_s": p50,
            "delay_p99_s": p99, "delay_max_s": most}


BEFORE_FIRST_POSTURE = "before the first leader posture: no target to measure against"
NOT_FINITE = "not finite"


def _non_finite(c: ControllerSeries, robot: RobotSeries) -> list[NonFiniteRecord]:
    """Where the series the metrics read hold samples that are not finite: by topic, field
    and why, each with how many and when (s)."""
    status = controller_state_topic(robot.name)
    first_posture = np.flatnonzero(np.isfinite(c.posture_age))
    answered_from = float(c.time[first_posture[0]]) if first_posture.size else math.inf
    found: list[NonFiniteRecord] = []

    def note(topic: str, field: str, time: FloatArray, values: FloatArray,
             unanswered: BoolArray | None = None) -> None:
        bad = ~np.isfinite(values)
        groups = [(bad, NOT_FINITE)] if unanswered is None else [
            (bad & unanswered, BEFORE_FIRST_POSTURE), (bad & ~unanswered, NOT_FINITE)]
        for where, reason in groups:
            if where.any():
                times = time[where]
                found.append({"topic": topic, "field": field, "reason": reason,
                              "samples": int(times.size), "first_time_s": float(times[0]),
                              "last_time_s": float(times[-1])})

    unanswered = c.time < answered_from
    note(status, ControllerKey.POSITION_ERROR, c.time, c.position_error, unanswered)
    note(status, ControllerKey.HEADING_ERROR, c.time, c.heading_error, unanswered)
    note(odom_topic(robot.name), "twist.twist.linear (speed)", robot.time, robot.speed)
    note(joint_states_topic(robot.name), "position[0] (phi)", robot.time, robot.phi)
    note(cmd_drive_topic(robot.name), "velocity[1] (omega)", robot.cmd_time, robot.cmd_omega)
    return found


def _follower(c: ControllerSeries, robot: RobotSeries, threshold: float,
              link: LinkSeries | None, slot_error: FloatArray | None,
              command_link: LinkSeries | None = None,
              models: tuple[LinkModel | None, LinkModel | None] = (None, None)
              ) -> FollowerMetrics:
    start = convergence_index(c.position_error, threshold)
    settled = slice(start, None) if start is not None else slice(0, 0)
    car = robot.car
    non_finite = _non_finite(c, robot)
    entry: FollowerMetrics = {
        "converged": start is not None,
        "convergence_time_s": None if start is None else float(c.time[start]),
        "rms_position_error_m": rms(c.position_error),
        "rms_position_error_after_convergence_m": rms(c.position_error[settled]),
        "final_position_error_m": last_finite(c.position_error),
        "max_abs_nu": max_abs(robot.speed),
        "max_abs_omega": max_abs(robot.cmd_omega),
        "max_abs_phi_deg": max_abs(np.rad2deg(robot.phi)),
        "max_abs_heading_error_after_convergence_deg": max_abs(
            np.rad2deg(c.heading_error[settled])),
        "final_heading_error_deg": last_finite(np.rad2deg(c.heading_error)),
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
        "non_finite_samples": sum(record["samples"] for record in non_finite),
        "non_finite": non_finite,
        "input": input_metrics(c),
    }
    if link is not None:
        entry["link"] = link_metrics(c, link, slot_error, models[0])
    if command_link is not None:
        entry["command_link"] = command_link_metrics(command_link, models[1])
    planner = planner_metrics(c)
    if planner is not None:
        entry["planner"] = planner
    return entry


def _link_models(run: RunData) -> dict[str, tuple[LinkModel | None, LinkModel | None]]:
    """Each follower's posture and command link models, from the scenario the bag carries
    (none without it)."""
    scenario = run.scenario
    if scenario is None:
        return {}
    # A perfect link in the scenario, yet one in the bag: not the scenario that ran them.
    return {spec.name: (_model(scenario.links.of(spec.name), i),
                        _model(scenario.links.command_of(spec.name), COMMAND_STREAMS + i))
            for i, spec in enumerate(scenario.formation.followers)}


def _model(spec: LinkSpec, stream: int) -> LinkModel | None:
    return None if spec.perfect else LinkModel(spec, stream)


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


def _in_window(time: FloatArray, start: float, stop: float, last: bool) -> BoolArray:
    """The samples of ``time`` from ``start`` to ``stop`` (s), ``stop`` itself only in the
    run's last window."""
    return np.asarray((time >= start) & ((time <= stop) if last else (time < stop)))


def _event_follower(c: ControllerSeries, robot: RobotSeries, start: float, stop: float,
                    last: bool, threshold: float) -> EventFollowerMetrics:
    window = _in_window(c.time, start, stop, last)
    settled = convergence_index(c.position_error[window], threshold)
    times = c.time[window]
    return {
        "reconvergence_time_s": None if settled is None else float(times[settled] - start),
        "peak_position_error_m": max_abs(c.position_error[window]),
        "max_abs_nu": max_abs(robot.speed[_in_window(robot.time, start, stop, last)]),
        "max_abs_omega": max_abs(robot.cmd_omega[_in_window(robot.cmd_time, start, stop,
                                                            last)]),
        "saturation_time_s": held_time(times, (c.saturated & ~c.diverged)[window]),
    }


def event_metrics(run: RunData, threshold: float) -> list[EventMetrics]:
    """Each event of the scenario the bag carries (none without one): over its window, every
    follower it touched (:class:`EventFollowerMetrics`)."""
    scenario = run.scenario
    if scenario is None or not scenario.events:
        return []
    dt = scenario.timing.dt
    end = float(run.robots[run.leader].time[-1])
    starts = [event.step * dt for event in scenario.events]
    stops = [*starts[1:], end]
    return [{"t_s": start, "kind": event.kind.value, "window_end_s": stop,
             "followers": {name: _event_follower(run.followers[name], run.robots[name], start,
                                                 stop, i == len(starts) - 1, threshold)
                           for name in event.followers if name in run.followers}}
            for i, (event, start, stop) in enumerate(zip(scenario.events, starts, stops,
                                                         strict=True))]


def compute_metrics(run: RunData, threshold: float = DEFAULT_THRESHOLD) -> Metrics:
    """The run's metrics (:class:`~fwds_bringup.analysis.metrics_model.Metrics`); ``threshold``
    in m."""
    slots = {} if run.scenario is None else {
        f.name: f.slot for f in run.scenario.formation.followers}
    models = _link_models(run)
    followers = {name: _follower(
        series, run.robots[name], threshold, run.links.get(name),
        slot_errors(run.robots[name], run.robots[run.leader], slots[name])
        if name in slots and name in run.links else None, run.command_links.get(name),
        models.get(name, (None, None)))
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
    events = event_metrics(run, threshold)
    if events:
        metrics["events"] = events
    held = (Mode.SEPARATION_HOLD, Mode.DEADLOCK)
    separation = separation_metrics(run, {
        name: held_time(series.time, np.isin(np.asarray(series.mode), held))
        for name, series in run.followers.items()})
    if separation is not None:
        metrics["separation"] = separation
    return metrics


def write_metrics(metrics: Metrics, path: Path) -> None:
    """Write ``metrics`` as JSON to ``path`` (parents created); refuses NaN and infinities."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
