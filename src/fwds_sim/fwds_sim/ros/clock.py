"""A node clock's time as an integer, without rclpy's ``Time`` object."""

from __future__ import annotations

from rclpy.clock import Clock


def clock_ns(clock: Clock) -> int:
    """``clock.now().nanoseconds`` (the same reading of the same clock): rclpy 7.1.6 builds
    and checks a ``Time`` around it on every call, about 4 % of a busy realtime node process,
    where every tick and every input is stamped or checked against the clock."""
    handle = clock.handle
    with handle:
        return int(handle.get_now().nanoseconds)
