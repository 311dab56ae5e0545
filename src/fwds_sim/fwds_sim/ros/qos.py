"""The QoS profiles of docs/dds_stack.md, "QoS", as rclpy profiles.
"""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def _reliable(depth: int, durability: DurabilityPolicy,
              deadline: Duration | None = None) -> QoSProfile:
    profile = QoSProfile(  # type: ignore[no-untyped-call]  # rclpy leaves __init__ untyped
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
        durability=durability)
    if deadline is not None:
        profile.deadline = deadline
    return profile


DATA_QOS = _reliable(100, DurabilityPolicy.VOLATILE)
"""Data topics: reliable, volatile, keep last 100."""


CLOCK_QOS = _reliable(10, DurabilityPolicy.VOLATILE)
"""``/clock``: reliable, volatile, keep last 10."""


GATE_QOS = _reliable(100, DurabilityPolicy.TRANSIENT_LOCAL)
"""``/fwds/ready`` and ``/fwds/start``: reliable, transient local, keep last 100."""


def deadline_qos(seconds: float) -> QoSProfile:
    """A data topic with a QoS deadline of ``seconds``.

    A subscription's requested deadline only matches publishers offering one no longer, so the
    publisher of a topic with a deadline (the leader posture in realtime) must offer one too.
    """
    return _reliable(100, DurabilityPolicy.VOLATILE, Duration(nanoseconds=round(seconds * 1e9)))
