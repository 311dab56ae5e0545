"""Metrics on hand-made runs whose answers are known."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from fwds_bringup.analysis.metrics import (
    compute_metrics,
    convergence_index,
    latency_metrics,
    write_metrics,
)
from fwds_bringup.analysis.metrics_model import FollowerMetrics, Metrics
from fwds_bringup.analysis.series import CarSeries, ControllerSeries, RobotSeries, RunData
from fwds_kinematics.arrays import BoolArray, FloatArray
from tests.support.metrics_support import valid_metrics

DT = 0.01
TIME: FloatArray = np.arange(1001, dtype=np.float64) * DT  # 0 .. 10 s


def _off() -> BoolArray:
    return np.zeros(TIME.size, dtype=np.bool_)


def _controller(error: FloatArray, *, heading: FloatArray | None = None,
                saturated: BoolArray | None = None, diverged: BoolArray | None = None,
                blown_up: BoolArray | None = None, mode: tuple[str, ...] | None = None,
                posture_age: FloatArray | None = None) -> ControllerSeries:
    zeros, counts = np.zeros(TIME.size), np.zeros(TIME.size, dtype=np.int64)
    return ControllerSeries(
        time=TIME, position_error=error, heading_error=zeros if heading is None else heading,
        reference_x=zeros, reference_y=zeros, reference_theta=zeros, reference_phi=zeros,
        mode=("tracking",) * TIME.size if mode is None else mode, frame_switches=counts + 3,
        saturated=_off() if saturated is None else saturated, guarded=_off(),
        blown_up=_off() if blown_up is None else blown_up, infeasible=_off(),
        diverged=_off() if diverged is None else diverged, rejected=counts,
        posture_age=zeros if posture_age is None else posture_age,
        solve_time=np.full(TIME.size, np.nan), fallbacks=counts)


def _robot(name: str, *, speed: float = 1.0, jammed: BoolArray | None = None) -> RobotSeries:
    """A car driving at ``speed`` (m/s, wheel rate 20 rad/s) that stands still where
    ``jammed``; its car status, every 10th step, counts the jams."""
    zeros = np.zeros(TIME.size)
    status = slice(None, None, 10)
    jam = _off() if jammed is None else jammed
    rising = jam & ~np.concatenate(([False], jam[:-1]))
    events = np.cumsum(rising, dtype=np.int64)
    car = CarSeries(TIME[status], jam[status], events[status], _off()[status],
                    np.zeros(TIME[status].size, dtype=np.int64))
    phi = np.full(TIME.size, np.deg2rad(30.0))
    return RobotSeries(name, TIME, zeros, zeros, zeros, phi, np.where(jam, 0.0, speed), zeros,
                       TIME, zeros + 20.0, zeros - 0.5, car, zeros + 20.0)


def _run(controller: ControllerSeries, follower: RobotSeries | None = None) -> RunData:
    return RunData(Path("bag"), "synthetic", "", "leader",
                   {"leader": _robot("leader"), "f1": follower or _robot("f1")},
                   {"f1": controller})


def _follower(metrics: Metrics) -> FollowerMetrics:
    return metrics["followers"]["f1"]


def _number(value: float | None) -> float:
    assert value is not None
    return value


def test_an_exponential_decay_converges_at_its_first_sample_below_the_threshold() -> None:
    # 1 m * exp(-t / 1 s) crosses 5 cm at t = ln 20 = 2.9957 s; the next sample is t = 3.00 s.
    metrics = compute_metrics(_run(_controller(np.exp(-TIME))), threshold=0.05)
    follower = _follower(metrics)
    assert follower["converged"] is True
    assert follower["convergence_time_s"] == pytest.approx(3.00, abs=1e-9)
    assert follower["final_position_error_m"] == pytest.approx(math.exp(-10.0))
    assert _number(follower["rms_position_error_after_convergence_m"]) < 0.05
    assert metrics["all_converged"] is True


def test_an_error_that_exceeds_the_threshold_again_and_stays_is_not_converged() -> None:
    error = np.exp(-TIME)
    error[TIME >= 6.0] = 0.2
    follower = _follower(compute_metrics(_run(_controller(error))))
    assert follower["converged"] is False
    assert follower["convergence_time_s"] is None
    assert follower["rms_position_error_after_convergence_m"] is None
    assert follower["max_abs_heading_error_after_convergence_deg"] is None


def test_an_excursion_above_the_threshold_moves_the_convergence_time_after_it() -> None:
    error = np.exp(-TIME)
    error[(TIME >= 6.0) & (TIME < 7.0)] = 0.2
    follower = _follower(compute_metrics(_run(_controller(error))))
    assert follower["converged"] is True
    assert follower["convergence_time_s"] == pytest.approx(7.0, abs=1e-9)


def test_the_final_sample_alone_above_the_threshold_means_no_convergence() -> None:
    assert convergence_index(np.array([0.01, 0.01, 0.06]), 0.05) is None
    assert convergence_index(np.array([0.01, 0.01, 0.01]), 0.05) == 0
    assert convergence_index(np.array([0.06, np.nan, 0.01]), 0.05) == 2


def test_rms_and_peaks_are_over_the_whole_run() -> None:
    error = np.full(TIME.size, 0.3)
    heading = np.deg2rad(np.where(TIME < 5.0, -20.0, 2.0))
    follower = _follower(compute_metrics(_run(_controller(error, heading=heading))))
    assert follower["rms_position_error_m"] == pytest.approx(0.3)
    assert follower["final_heading_error_deg"] == pytest.approx(2.0)
    assert follower["max_abs_nu"] == pytest.approx(1.0)
    assert follower["max_abs_omega"] == pytest.approx(0.5)
    assert follower["max_abs_phi_deg"] == pytest.approx(30.0)
    assert follower["frame_switches"] == 3


def test_flag_times_count_the_held_intervals() -> None:
    saturated, jammed = _off(), _off()
    saturated[100:200] = True  # 1 s from t = 1 s
    jammed[300:500] = jammed[700:710] = True  # two jams; the status sees 2 s + 0.1 s
    follower = _follower(compute_metrics(_run(_controller(np.exp(-TIME), saturated=saturated),
                                              _robot("f1", jammed=jammed))))
    assert follower["saturation_time_s"] == pytest.approx(1.0)
    assert follower["jam_events"] == 2
    assert follower["jammed_time_s"] == pytest.approx(2.1)


def test_input_reports_the_posture_age_percentiles_and_each_stale_stretch() -> None:
    # No posture for the first 0.5 s, then ages 0..9 ms cycling; stale 2-3 s and 6-6.5 s.
    age = np.where(TIME < 0.5, np.nan, (np.arange(TIME.size) % 10) * 1e-3)
    stale = ((TIME >= 2.0) & (TIME < 3.0 - 1e-9)) | ((TIME >= 6.0) & (TIME < 6.5 - 1e-9))
    mode = tuple("stale input" if s else "tracking" for s in stale)
    entry = compute_metrics(_run(_controller(np.zeros(TIME.size), mode=mode,
                                             posture_age=age)))["followers"]["f1"]
    taken = age[np.isfinite(age)]
    assert entry["input"]["posture_age_p50_s"] == pytest.approx(np.percentile(taken, 50))
    assert entry["input"]["posture_age_p99_s"] == pytest.approx(0.009)
    assert entry["input"]["posture_age_max_s"] == pytest.approx(0.009)
    assert entry["input"]["stale_time_s"] == pytest.approx(1.5)
    assert entry["input"]["longest_stale_s"] == pytest.approx(1.0)


def test_input_ages_are_null_when_no_posture_came() -> None:
    entry = compute_metrics(_run(_controller(np.zeros(TIME.size),
                                             posture_age=np.full(TIME.size, np.nan))))
    ages = entry["followers"]["f1"]["input"]
    assert ages["posture_age_p50_s"] is None and ages["posture_age_max_s"] is None


def test_short_jams_between_two_car_statuses_count_every_step_standing_still() -> None:
    # 12 jams of 3 or 2 steps (34 steps: 0.34 s), none at a status (every 10th step).
    jammed = _off()
    for i, steps in enumerate([3] * 10 + [2] * 2):
        start = 45 + 40 * i
        jammed[start:start + steps] = True
    follower = _follower(compute_metrics(_run(_controller(np.exp(-TIME)),
                                              _robot("f1", jammed=jammed))))
    assert follower["jam_events"] == 12
    assert follower["jammed_time_s"] == pytest.approx(0.34)


def test_a_car_that_stands_still_without_a_drive_command_is_not_jammed() -> None:
    standing = _robot("f1", speed=0.0)
    idle = dataclasses.replace(standing, wheel_rate=np.zeros(TIME.size))
    unknown = dataclasses.replace(standing, wheel_rate=np.full(TIME.size, np.nan))
    for robot, jammed_time in ((standing, 10.0), (idle, 0.0), (unknown, 0.0)):
        follower = _follower(compute_metrics(_run(_controller(np.exp(-TIME)), robot)))
        assert follower["jammed_time_s"] == pytest.approx(jammed_time)


def test_a_follower_stopped_by_the_divergence_guard_is_not_saturated_after_it() -> None:
    # The controller's limits still flag the raw command; the command it sends is zero.
    saturated, diverged = ~_off(), _off()
    diverged[400:] = True
    follower = _follower(compute_metrics(_run(_controller(np.exp(-TIME), saturated=saturated,
                                                          diverged=diverged))))
    assert follower["saturation_time_s"] == pytest.approx(4.0)


def test_divergence_and_blow_up_report_when_they_first_happened() -> None:
    diverged, blown_up = _off(), _off()
    diverged[400:] = True
    blown_up[[250, 400]] = True
    metrics = compute_metrics(_run(_controller(np.exp(-TIME), diverged=diverged,
                                               blown_up=blown_up)))
    follower = _follower(metrics)
    assert metrics["any_diverged"] is True
    assert follower["diverged"] is True
    assert follower["diverged_time_s"] == pytest.approx(4.0)
    assert follower["blown_up"] is True
    assert follower["first_blow_up_time_s"] == pytest.approx(2.5)


def test_metrics_json_has_no_nan_and_statistics_pass_over_samples_that_are_not_finite(
        tmp_path: Path) -> None:
    error = np.exp(-TIME)
    error[-1] = np.nan
    heading = np.full(TIME.size, np.inf)
    metrics = compute_metrics(_run(_controller(error, heading=heading)))
    path = tmp_path / "out" / "metrics.json"
    write_metrics(metrics, path)
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    follower = valid_metrics(path)["followers"]["f1"]
    assert follower["final_position_error_m"] == pytest.approx(math.exp(-TIME[-2]))
    assert follower["rms_position_error_m"] == pytest.approx(
        math.sqrt(np.mean(np.exp(-TIME[:-1]) ** 2)))
    assert follower["converged"] is True
    assert follower["final_heading_error_deg"] is None  # not one finite sample
    assert follower["non_finite_samples"] == 1 + TIME.size
    records = {r["field"]: r for r in follower["non_finite"]}
    assert records["position_error_m"] == {
        "topic": "/f1/controller_state", "field": "position_error_m",
        "reason": "not finite", "samples": 1, "first_time_s": 10.0, "last_time_s": 10.0}
    assert records["heading_error_rad"]["samples"] == TIME.size


def test_statuses_before_the_first_leader_posture_are_counted_apart_and_not_measured() -> None:
    # A delayed link: no posture for the first 0.2 s, so no target and no error then.
    waiting = TIME < 0.195
    error = np.where(waiting, np.nan, np.exp(-TIME))
    ages = np.where(waiting, np.nan, 0.2)
    mode = tuple("stale input" if w else "tracking" for w in waiting)
    follower = _follower(compute_metrics(_run(_controller(
        error, heading=np.where(waiting, np.nan, 0.0), posture_age=ages, mode=mode))))
    assert follower["rms_position_error_m"] == pytest.approx(
        math.sqrt(np.mean(np.exp(-TIME[~waiting]) ** 2)))
    assert follower["non_finite_samples"] == 2 * 20
    assert {(r["field"], r["reason"], r["samples"], r["last_time_s"])
            for r in follower["non_finite"]} == {
        (field, "before the first leader posture: no target to measure against", 20, 0.19)
        for field in ("position_error_m", "heading_error_rad")}


def test_convergence_passes_over_samples_that_are_not_finite() -> None:
    error = np.array([np.nan, 1.0, 0.01, np.nan, 0.02, 0.01])
    assert convergence_index(error, 0.05) == 2
    assert convergence_index(np.array([np.nan, 0.01, 0.02]), 0.05) == 1
    assert convergence_index(np.array([0.01, 0.01, 1.0, np.nan]), 0.05) is None
    assert convergence_index(np.full(3, np.nan), 0.05) is None


def test_write_metrics_refuses_a_nan(tmp_path: Path) -> None:
    metrics = compute_metrics(_run(_controller(np.exp(-TIME))))
    metrics["duration_s"] = float("nan")
    with pytest.raises(ValueError, match="not JSON compliant"):
        write_metrics(metrics, tmp_path / "metrics.json")
    assert not (tmp_path / "metrics.json").exists()


def test_a_follower_on_the_planner_has_its_solve_times_and_fallbacks() -> None:
    solve_time = np.where(TIME >= 0.0, 0.002, np.nan)
    solve_time[::2] = 0.004
    fallbacks = np.cumsum(TIME[-1] / 2 < TIME).astype(np.int64)
    controller = dataclasses.replace(_controller(np.exp(-TIME)), solve_time=solve_time,
                                     fallbacks=fallbacks)
    planner = compute_metrics(_run(controller))["followers"]["f1"]["planner"]
    assert planner == {"solves": TIME.size, "solve_time_p50_s": pytest.approx(
        float(np.median(solve_time))), "solve_time_p99_s": pytest.approx(0.004),
        "solve_time_max_s": 0.004, "fallbacks": int(fallbacks[-1])}
    assert planner["fallbacks"] > 0


def test_write_metrics_writes_the_keys_in_the_documented_order(tmp_path: Path) -> None:
    metrics = compute_metrics(dataclasses.replace(
        _run(_controller(np.exp(-TIME))), command_delays_ns=np.array([1_000_000])))
    write_metrics(metrics, tmp_path / "metrics.json")
    written = valid_metrics(tmp_path / "metrics.json")
    assert list(written) == ["scenario", "duration_s", "samples", "threshold_m",
                             "all_converged", "any_diverged", "followers", "latency",
                             "missed_deadlines"]
    # A follower without an impaired link has no `link` nor `command_link`, one on a
    # closed-form law no `planner`: the other keys, in their order.
    assert list(written["followers"]["f1"]) == [
        key for key in FollowerMetrics.__annotations__
        if key not in ("link", "command_link", "planner")]
    assert written["missed_deadlines"] is None  # no scenario: no controller period


def test_the_top_level_describes_the_run() -> None:
    metrics = compute_metrics(_run(_controller(np.exp(-TIME))), threshold=0.1)
    assert {k: metrics[k] for k in ("scenario", "duration_s", "samples", "threshold_m")} == {
        "scenario": "synthetic", "duration_s": pytest.approx(10.0), "samples": TIME.size,
        "threshold_m": 0.1}
    assert metrics["any_diverged"] is False


def test_latency_percentiles_and_missed_deadlines() -> None:
    latencies = [int(v * 1e6) for v in (1.0, 2.0, 3.0, 4.0, 30.0)]  # ms -> ns
    metrics = latency_metrics(latencies, deadline=0.02)
    latency = metrics["latency"]
    assert latency["p50_ms"] == pytest.approx(3.0)
    assert latency["samples"] == 5
    assert latency["deadline_ms"] == pytest.approx(20.0)
    assert metrics["missed_deadlines"] == 1
    empty = latency_metrics([], deadline=0.02)["latency"]
    assert empty["p50_ms"] is None
    assert math.isclose(_number(latency["p99_ms"]), 30.0 - 0.04 * 26.0)
