"""The nodes' plumbing that needs no DDS: pairing by stamp, a link's copies by step and by
stamp, ranges, realtime stamp checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from fwds_kinematics.leader_input import NewestInput
from fwds_sim.ros.inputs import (
    RejectionCounter,
    StampPairing,
    StepCopies,
    check_realtime_stamp,
    take_by_step,
)
from fwds_sim.ros.params import POSITIVE, STEER_ANGLE, Range
from fwds_sim.wire.errors import BadMessageError, RejectReason


def test_inputs_pair_by_stamp_whatever_the_order_and_the_latest_counts() -> None:
    pairing = StampPairing[str](("odom", "joints"))
    assert pairing.put("odom", 20, "odom 20") is None
    assert pairing.put("odom", 10, "odom 10, first") is None
    assert pairing.put("odom", 10, "odom 10, again") is None
    assert pairing.put("joints", 20, "joints 20") == {"odom": "odom 20", "joints": "joints 20"}
    assert pairing.put("joints", 10, "joints 10") == {"odom": "odom 10, again",
                                                      "joints": "joints 10"}
    with pytest.raises(KeyError):
        pairing.put("posture", 10, "not an input")


def test_the_pairing_keeps_at_most_its_capacity_dropping_the_oldest() -> None:
    pairing = StampPairing[int](("a", "b"), capacity=3)
    for stamp in (5, 1, 4, 2):
        pairing.put("a", stamp, stamp)
    assert pairing.dropped == 1
    assert pairing.put("b", 1, 1) is None  # 1 was the oldest: gone
    assert pairing.put("b", 2, 2) == {"a": 2, "b": 2}


def test_a_links_copies_complete_the_step_whose_status_counts_them() -> None:
    copies = StepCopies[bytes]()
    assert copies.copy(b"a") == []  # step 0's status not in yet
    assert copies.status(0, 1) == [(0, [b"a"])]
    assert copies.status(10, 0) == [(10, [])]  # a step without copies is complete at once
    assert copies.status(20, 2) == []  # its copies come after it
    assert copies.copy(b"b") == []
    assert copies.copy(b"c") == [(20, [b"b", b"c"])]
    assert copies.copy(b"d") == []
    assert copies.rest() == [b"d"]  # a run cut short keeps what it received
    assert copies.rest() == []


@dataclass(frozen=True)
class _Copy:
    stamp_ns: int


class _Logger:
    def warning(self, *_: object, **__: object) -> None:
        pass


class _Node:
    def get_logger(self) -> _Logger:
        return _Logger()


def test_a_steps_copies_are_taken_by_stamp_and_the_rest_refused_and_counted() -> None:
    newest = NewestInput[_Copy]()
    rejections = RejectionCounter(_Node())  # type: ignore[arg-type]
    dt = 0.01
    take_by_step(newest, [_Copy(30_000_000), None, _Copy(10_000_000), _Copy(30_000_000)], dt,
                 "posture", rejections, "/f/leader_posture")
    assert newest.stamp_ns == 3 and newest.value == _Copy(30_000_000)  # keyed by step
    assert rejections.counts() == {RejectReason.OUT_OF_ORDER: 1, RejectReason.DUPLICATE: 1}


def test_ranges_check_and_say_what_they_allow() -> None:
    assert 1e-9 in POSITIVE and 0.0 not in POSITIVE
    assert math.pi / 2 in STEER_ANGLE and 1.6 not in STEER_ANGLE
    assert STEER_ANGLE.describe(infinite=False) == "a finite number in (0, 1.5708]"
    assert POSITIVE.describe(infinite=True) == "a number > 0"
    assert Range(high=1.0, high_open=True).describe(infinite=False) == "a finite number < 1"


def test_realtime_stamps_too_far_ahead_or_too_old_are_refused() -> None:
    now = 100 * 10**9
    check_realtime_stamp(now - 10**8, now, max_age=0.5)
    check_realtime_stamp(now + 4 * 10**8, now, max_age=0.5)
    for stamp, reason in ((now + 6 * 10**8, RejectReason.FUTURE_STAMP),
                          (now - 6 * 10**8, RejectReason.STALE_STAMP)):
        with pytest.raises(BadMessageError) as caught:
            check_realtime_stamp(stamp, now, max_age=0.5)
        assert caught.value.reason is reason
