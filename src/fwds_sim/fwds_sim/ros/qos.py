"""The QoS table (:mod:`fwds_sim.wire.qos`) as rclpy profiles."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fwds_sim.wire.qos import QOS, QosKind, QosSpec, with_deadline
from fwds_sim.wire.time import nanoseconds


def profile(spec: QosSpec) -> QoSProfile:
    """The rclpy profile of one QoS class."""
    qos = QoSProfile(  # type: ignore[no-untyped-call]  # rclpy leaves __init__ untyped
        history=HistoryPolicy.KEEP_ALL if spec.keep_all else HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local
                    else DurabilityPolicy.VOLATILE))
    if spec.deadline is not None:
        qos.deadline = Duration(nanoseconds=nanoseconds(spec.deadline))
    return qos


PROFILES = {kind: profile(spec) for kind, spec in QOS.items()}
"""Each QoS class's rclpy profile."""
DATA_QOS = PROFILES[QosKind.DATA]
"""Data topics: reliable, volatile, keep all."""
CLOCK_QOS = PROFILES[QosKind.CLOCK]
"""``/clock``: reliable, volatile, keep all."""
GATE_QOS = PROFILES[QosKind.GATE]
"""``/fwds/ready`` and ``/fwds/start``: reliable, transient local, keep last 100."""


def deadline_qos(seconds: float, spec: QosSpec = QOS[QosKind.DATA]) -> QoSProfile:
    """``spec`` with a QoS deadline of ``seconds`` (the leader posture in realtime)."""
    return profile(with_deadline(spec, seconds))
