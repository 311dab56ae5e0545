"""The start gate (docs/dds_stack.md): a node announces itself on ``/fwds/ready`` once its
publishers have matched, then waits for ``/fwds/start``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rclpy.node import Node
from rclpy.publisher import Publisher
from std_msgs.msg import Header, String

from fwds_sim.ros.origin import Matched
from fwds_sim.ros.params import Common
from fwds_sim.ros.qos import GATE_QOS
from fwds_sim.wire.contract import READY_TOPIC, START_TOPIC

GATE_POLL_PERIOD = 0.02
"""How often (s) the start gate checks its publishers' matches."""


class StartGate:
    """docs/dds_stack.md, "Start gate", for one node.

    Polls until every publisher has matched its ``subscribers`` count, every subscription its
    ``publishers`` count (a guarded one: identified that many trusted publishers) and the
    start's subscription its publisher (else a start sent at once can wait on discovery: seen
    as a node starting ~1 s late under load), then publishes the node's name on
    ``/fwds/ready``; on
    ``/fwds/start`` (and not before it is ready) calls ``on_start`` once with the start header.
    Until then the node publishes nothing else, but it does take in messages: another node may
    start, and publish, before this one sees the start.
    """

    def __init__(self, node: Node, publishers: Iterable[Publisher],
                 subscriptions: Iterable[Matched], common: Common,
                 on_start: Callable[[Header], None]) -> None:
        self._node = node
        self._waits: list[tuple[str, Callable[[], int], int]] = [
            (pub.topic_name, pub.get_subscription_count, common.subscribers.get(pub.topic_name, 0))
            for pub in publishers] + [
            (sub.topic_name, sub.get_publisher_count, common.publishers.get(sub.topic_name, 0))
            for sub in subscriptions]
        self._on_start = on_start
        self._start: Header | None = None
        self.ready = False
        self.started = False
        self._ready_pub = node.create_publisher(String, READY_TOPIC, GATE_QOS)
        self._start_sub = node.create_subscription(Header, START_TOPIC, self._take_start,
                                                   GATE_QOS)
        self._waits.append((START_TOPIC, self._start_sub.get_publisher_count, 1))
        self._poll = node.create_timer(GATE_POLL_PERIOD, self._check)

    def missing(self) -> dict[str, tuple[int, int]]:
        """Topics whose endpoints have not all matched yet: topic -> (matched, required)."""
        return {topic: (matched(), n) for topic, matched, n in self._waits if matched() < n}

    def _check(self) -> None:
        if self.missing():
            return
        self._poll.cancel()  # type: ignore[no-untyped-call]
        self.ready = True
        self._ready_pub.publish(String(data=self._node.get_name()))
        self._node.get_logger().info(  # type: ignore[no-untyped-call]
            "ready: every publisher and subscription has matched")
        self._begin()

    def _take_start(self, msg: Header) -> None:
        self._start = msg
        self._begin()

    def _begin(self) -> None:
        if self.ready and self._start is not None and not self.started:
            self.started = True
            self._on_start(self._start)
