"""The controller state topic (:mod:`fwds_sim.wire.controller_state`): a status's numbers as a
``sensor_msgs/JointState`` that rosbags reads by joint name, read back one message or a whole
topic at once alike, a bad code or another layout refused by name; and the health throttle
that decides when a status goes on ``/diagnostics``."""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
import pytest

from fwds_bringup.bag.format import TYPESTORE
from fwds_kinematics.state import Posture
from fwds_sim.wire.contract import JOINT_STATE_TYPE, MODES, WORLD_FRAME, ControllerKey
from fwds_sim.wire.controller_state import (
    INDEX,
    STATE_NAMES,
    controller_state_cdr,
    controller_state_payloads,
    read_controller_state,
    read_state_columns,
    state_values,
)
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.status import (
    HEALTH_PERIOD_NS,
    ControllerStatus,
    HealthThrottle,
    controller_health,
)


def _statuses(count: int, seed: int = 3) -> list[ControllerStatus]:
    rng = np.random.default_rng(seed)
    found = []
    for i in range(count):
        saturated, guarded, blown_up, infeasible, diverged = (
            bool(f) for f in rng.integers(0, 2, size=5))
        found.append(ControllerStatus(
            "f1", float(rng.normal()), float(rng.normal()), Posture.of(*rng.normal(size=4) * 1e3),
            Posture.of(*rng.normal(size=4)), MODES[i % len(MODES)], i // 7, saturated, guarded,
            blown_up, infeasible, diverged,
            rejected={RejectReason.DUPLICATE: i, RejectReason.MALFORMED: 2} if i % 5 else {},
            posture_age=math.nan if i == 0 else float(rng.exponential()),
            solve_time=math.nan if i % 3 else float(rng.exponential()), fallbacks=i // 4))
    return found


def test_a_status_reads_back_by_joint_name_in_rosbags_and_as_itself() -> None:
    for i, status in enumerate(_statuses(20)):
        raw = controller_state_cdr(1_000_000_007 * i, status)
        message = cast(Any, TYPESTORE.deserialize_cdr(raw, JOINT_STATE_TYPE))
        assert message.header.frame_id == WORLD_FRAME
        by_name = dict(zip(message.name, message.position.tolist(), strict=True))
        assert by_name[ControllerKey.POSITION_ERROR] == status.position_error
        assert by_name[ControllerKey.REFERENCE_X] == float(status.reference.x)
        assert by_name[ControllerKey.REJECTED] == sum(status.rejected.values())
        assert len(message.velocity) == len(message.effort) == 0
        state = read_controller_state(raw)
        assert state.stamp_ns == 1_000_000_007 * i
        assert (state.mode, state.frame_switches, state.rejected) == (
            status.mode, status.frame_switches, sum(status.rejected.values()))
        assert (state.saturated, state.guarded, state.blown_up, state.infeasible,
                state.diverged) == (status.saturated, status.guarded, status.blown_up,
                                    status.infeasible, status.diverged)
        for got, sent in ((state.reference, status.reference), (state.state, status.state)):
            assert [float(v) for v in (got.x, got.y, got.theta, got.phi)] == [
                float(v) for v in (sent.x, sent.y, sent.theta, sent.phi)]
        for got_value, sent_value in ((state.posture_age, status.posture_age),
                                      (state.solve_time, status.solve_time)):
            assert got_value == sent_value or (math.isnan(got_value) and math.isnan(sent_value))
        assert state.fallbacks == status.fallbacks


def test_a_whole_topic_reads_back_as_each_message_does_and_packs_as_each_is_built() -> None:
    statuses = _statuses(60)
    stamps = np.arange(60, dtype=np.int64)[::-1] * 5_000_000  # out of order
    payloads = [controller_state_cdr(int(t), s) for t, s in zip(stamps, statuses, strict=True)]
    values = np.array([state_values(s) for s in statuses], dtype=np.float64)
    assert controller_state_payloads(stamps, values) == payloads
    columns = read_state_columns(payloads)
    np.testing.assert_array_equal(columns.stamps_ns, stamps)
    for i, raw in enumerate(payloads):
        one = read_controller_state(raw)
        assert columns.modes()[i] == one.mode
        assert columns.counts(ControllerKey.FRAME_SWITCHES)[i] == one.frame_switches
        assert bool(columns.flags(ControllerKey.DIVERGED)[i]) == one.diverged
        assert columns.column(ControllerKey.HEADING_ERROR)[i] == one.heading_error


@pytest.mark.parametrize(("name", "bad"), [(ControllerKey.MODE, len(MODES)),
                                           (ControllerKey.MODE, 0.5),
                                           (ControllerKey.SATURATED, 2.0),
                                           (ControllerKey.FRAME_SWITCHES, -1.0),
                                           (ControllerKey.REJECTED, math.nan)])
def test_a_bad_code_is_refused_naming_the_field(name: str, bad: float) -> None:
    values = np.array([state_values(_statuses(1)[0])])
    values[0, INDEX[name]] = bad
    (raw,) = controller_state_payloads(np.array([0]), values)
    for read in (read_controller_state, lambda r: read_state_columns([r])):
        with pytest.raises(BadMessageError, match=name) as caught:
            read(raw)
        assert caught.value.reason is RejectReason.MALFORMED


def test_a_message_of_another_layout_is_refused() -> None:
    raw = controller_state_cdr(0, _statuses(1)[0])
    other = raw.replace(STATE_NAMES[0].encode(), b"x" * len(STATE_NAMES[0]))
    with pytest.raises(BadMessageError, match="controller state layout"):
        read_controller_state(other)
    with pytest.raises(BadMessageError, match="message 1 is not"):
        read_state_columns([raw, other])


def test_the_throttle_sends_the_first_each_change_and_one_a_period_else() -> None:
    throttle = HealthThrottle()
    step = HEALTH_PERIOD_NS // 20
    sent = [k for k in range(100)
            if throttle.due(k * step, "warn" if 30 <= k < 33 else "ok")]
    assert sent == [0, 20, 30, 33, 53, 73, 93]


def test_a_controllers_health_changes_with_its_rejections_not_its_numbers() -> None:
    status = _statuses(2)[1]
    moved = ControllerStatus(**{**status.__dict__, "position_error": 7.0})
    assert controller_health(moved) == controller_health(status)
    rejected = ControllerStatus(**{**status.__dict__,
                                   "rejected": {RejectReason.NOT_FINITE: 1}})
    assert controller_health(rejected) != controller_health(status)


def test_a_recording_made_before_the_planners_names_reads_as_no_solve_and_no_fallback(
        ) -> None:
    status = _statuses(2)[1]
    values = state_values(status)
    older = cast(Any, TYPESTORE.deserialize_cdr(controller_state_cdr(5, status),
                                                JOINT_STATE_TYPE))
    names, positions = list(STATE_NAMES[:-2]), values[:-2]

    def decode(raw: bytes) -> tuple[int, list[str], list[float]]:
        assert raw == b"older"
        return 5, names, positions

    columns = read_state_columns([b"older"], decode)
    assert math.isnan(columns.column(ControllerKey.SOLVE_TIME)[0])
    assert columns.counts(ControllerKey.FALLBACKS)[0] == 0
    assert columns.column(ControllerKey.POSITION_ERROR)[0] == older.position[0]
