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
    """Reliable, volatile, keep all: every step's message is needed."""
    CLOCK = "clock"
    """Reliable, volatile, keep all."""
    GATE = "gate"
    """Reliable, transient local, keep last 100."""
    LATEST = "latest"
    """Best effort, volatile, keep last 10: a realtime input read as best effort, so that a
    lost sample is not waited for (a reliable reader holds later samples until it is
    repaired); writers stay reliable, which a best-effort reader matches."""


@dataclass(frozen=True)
class QosSpec:
    """One QoS class: keep-last ``depth`` or keep all, reliable or best effort, volatile or
    transient local, and a deadline (s; None: none).

    Keep all: a reader never drops a sample it has not taken. With keep last, a burst from
    another publisher of the topic (a forger repeating each message twenty times) pushed the
    one real message of a lockstep step out of a node's history, and the run stalled waiting
    for it (tests/fwds_bringup/dds/test_security.py); a keep-all reader holds it, and a
    reliable writer waits for room instead."""

    depth: int
    reliable: bool = True
    transient_local: bool = False
    deadline: float | None = None
    keep_all: bool = False


QOS = {QosKind.DATA: QosSpec(100, keep_all=True), QosKind.CLOCK: QosSpec(10, keep_all=True),
       QosKind.GATE: QosSpec(100, transient_local=True),
       QosKind.LATEST: QosSpec(10, reliable=False)}
"""Every QoS class of the contract."""


def with_deadline(spec: QosSpec, seconds: float) -> QosSpec:
    """``spec`` with a deadline of ``seconds``: a subscription's requested deadline only
    matches publishers offering one no longer, so both ends of such a topic use this."""
    return QosSpec(spec.depth, spec.reliable, spec.transient_local, seconds, spec.keep_all)


class RealtimeInputs(enum.Enum):
    """How a realtime run's nodes (and its recorder) read the data topics."""

    RELIABLE = "reliable"
    """As written (:attr:`QosKind.DATA`): every sample, in order, each lost one repaired."""
    BEST_EFFORT = "best_effort"
    """:attr:`QosKind.LATEST`: what arrives, when it arrives."""

    @property
    def kind(self) -> QosKind:
        """The QoS class of a data topic's subscription."""
        return QosKind.DATA if self is RealtimeInputs.RELIABLE else QosKind.LATEST


DEFAULT_REALTIME_INPUTS = RealtimeInputs.BEST_EFFORT
"""Measured across hosts with packet loss on a follower's link (docs/decisions.md):
read reliably, a lost sample holds the later ones until it is repaired (command latency p99
1.3-2.1 s at 5-40 % loss, the follower off its slot); best effort keeps p99 at 8-14 ms and the
formation converged at up to 40 % loss."""
DEFAULT_REALTIME_DEPTH = 10
"""Keep-last depth of a realtime run's data topics (docs/decisions.md)."""


@dataclass(frozen=True)
class RealtimeQos:
    """How a realtime run writes and reads its data topics: writers reliable, keep last
    ``depth``; readers as ``reading`` says, keep last ``depth`` (a reliable writer repairs
    only what is still in its history: a shallow one gives up on a lost sample sooner)."""

    reading: RealtimeInputs = DEFAULT_REALTIME_INPUTS
    depth: int = DEFAULT_REALTIME_DEPTH

    def __post_init__(self) -> None:
        if self.depth < 1:
            msg = f"a history depth is at least 1 sample, got {self.depth}"
            raise ValueError(msg)

    @property
    def reader(self) -> QosSpec:
        """A data topic's subscription."""
        return QosSpec(self.depth, reliable=self.reading is RealtimeInputs.RELIABLE)

    @property
    def writer(self) -> QosSpec:
        """A data topic's publisher."""
        return QosSpec(self.depth)


DEFAULT_REALTIME = RealtimeQos()
"""How a realtime run's nodes write and read the data topics unless told."""
