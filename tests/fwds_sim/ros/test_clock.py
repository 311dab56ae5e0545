"""A clock's time as an integer (:mod:`fwds_sim.ros.clock`): the reading ``now()`` gives."""

from __future__ import annotations

import pytest
from rclpy.clock import Clock
from rclpy.clock_type import ClockType

from fwds_sim.ros.clock import clock_ns


@pytest.mark.parametrize("kind", [ClockType.SYSTEM_TIME, ClockType.ROS_TIME,
                                  ClockType.STEADY_TIME])
def test_the_reading_lies_between_two_readings_of_now(kind: ClockType) -> None:
    clock = Clock(clock_type=kind)
    before = clock.now().nanoseconds
    read = clock_ns(clock)
    after = clock.now().nanoseconds
    assert isinstance(read, int) and before <= read <= after
