"""The QoS table of docs/dds_stack.md, "QoS": each class of topic defined once, as plain data.

The node plumbing turns it into rclpy profiles (:mod:`fwds_sim.ros.qos`) and the bag layer
into the offered-QoS records of rosbag2 metadata (:mod:`fwds_bringup.bag.format`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class QosKind(enum.Enum):
    """The QoS classes of the run's topics."""

    DATA = "data"
    """Reliable, volatile, keep last 100."""
    CLOCK = "clock"
    """Reliable, volatile, keep last 10."""
    GATE = "gate"
    """Reliable, transient local, keep last 100."""


@dataclass(frozen=True)
class QosSpec:
    """One QoS class: keep-last ``depth``, reliable or best effort, volatile or transient
    local, and a deadline (s; None: none)."""

    depth: int
    reliable: bool = True
    transient_local: bool = False
    deadline: float | None = None


QOS = {QosKind.DATA: QosSpec(100), QosKind.CLOCK: QosSpec(10),
       QosKind.GATE: QosSpec(100, transient_local=True)}
"""Every QoS class of the contract."""


def with_deadline(kind: QosKind, seconds: float) -> QosSpec:
    """``kind``'s QoS with a deadline of ``seconds``: a subscription's requested deadline only
    matches publishers offering one no longer, so both ends of such a topic use this."""
    spec = QOS[kind]
    return QosSpec(spec.depth, spec.reliable, spec.transient_local, seconds)
