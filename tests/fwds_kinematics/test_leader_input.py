"""A follower's leader input: stamps decide what is taken, staleness by the newest's age, and
the slow stop on stale input."""

from __future__ import annotations

import pytest

from fwds_kinematics.leader_input import Freshness, NewestInput, slow_to_stop
from fwds_kinematics.state import DriveInput


def test_the_newest_stamp_is_taken_and_duplicates_and_late_arrivals_are_not() -> None:
    newest = NewestInput[str]()
    assert newest.offer(100, "a") is Freshness.NEWER
    assert newest.offer(300, "c") is Freshness.NEWER
    assert newest.offer(200, "b") is Freshness.OUT_OF_ORDER  # overtaken by c on the way
    assert newest.offer(300, "c again") is Freshness.DUPLICATE
    assert (newest.stamp_ns, newest.value) == (300, "c")
    assert newest.offer(301, "d") is Freshness.NEWER


def test_staleness_is_the_newest_inputs_age_against_the_timeout() -> None:
    newest = NewestInput[int]()
    assert newest.age_ns(1_000) is None
    assert newest.stale(1_000, 500)  # nothing yet
    newest.offer(1_000, 1)
    assert newest.age_ns(1_400) == 400
    assert not newest.stale(1_500, 500)  # exactly the timeout old: still fresh
    assert newest.stale(1_501, 500)
    newest.offer(900, 0)  # an older arrival does not make it fresh
    assert newest.stale(1_501, 500)


@pytest.mark.parametrize("nu", [1.0, -1.0])
def test_stale_input_slows_the_drive_to_a_stop_without_reversing_and_stops_steering(
        nu: float) -> None:
    command, speeds = DriveInput.of(nu, 0.7), []
    for _ in range(8):
        command = slow_to_stop(command, max_decel=10.0, period=0.02)
        speeds.append(float(command.nu))
        assert float(command.omega) == 0.0
    assert speeds[:4] == pytest.approx([0.8 * nu, 0.6 * nu, 0.4 * nu, 0.2 * nu])
    assert speeds[5:] == [0.0, 0.0, 0.0]
    assert all(abs(s) <= 1.0 and s * nu >= 0.0 for s in speeds)
