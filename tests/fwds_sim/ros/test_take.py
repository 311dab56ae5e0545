"""A guarded subscription over DDS (:mod:`fwds_sim.ros.take`, :mod:`fwds_sim.ros.origin`):
each message comes with its publisher's GID, the one graph introspection gives the endpoint,
and only the trusted node's messages reach the callback."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pytest
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState

from fwds_sim.ros.inputs import RejectionCounter
from fwds_sim.ros.origin import GuardedSubscription, Origins, TopicGuard
from fwds_sim.ros.qos import DATA_QOS
from fwds_sim.wire.errors import RejectReason
from tests.support.ros_support import RosDomain

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]

TOPIC = "/guarded"


def _message(position: float) -> JointState:
    return JointState(name=["j"], position=[position])


Spin = Callable[[Callable[[], bool], float], bool]


@contextmanager
def _nodes(domain: RosDomain, *names: str
           ) -> Iterator[tuple[list[Node], Spin, list[GuardedSubscription]]]:
    """Nodes of these names (``ns/name`` for a namespace) on an executor of their own, a
    spin-until, and a list for the guarded subscriptions to free; on the way out the executor
    lets go of everything before it is freed (the order the node processes keep: freeing a
    waitable the executor holds crashes, and one left to the collector can be freed in a
    forked child, which crashes too)."""
    nodes = [Node(name.rpartition("/")[2], namespace="/" + name.rpartition("/")[0],
                  context=domain.context) for name in names]
    executor = EventsExecutor(context=domain.context)
    for node in nodes:
        executor.add_node(node)

    def spin_until(done: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() > end:
                return False
            executor.spin_once(timeout_sec=0.02)
        return True

    guarded: list[GuardedSubscription] = []
    try:
        yield nodes, spin_until, guarded
    finally:
        executor.shutdown()
        for subscription in guarded:
            subscription.destroy()
        for node in nodes:
            node.destroy_node()  # type: ignore[no-untyped-call]


def test_only_the_trusted_publishers_messages_pass_and_the_other_is_a_conflict(
        ros_domain: RosDomain) -> None:
    with _nodes(ros_domain, "trusted", "elsewhere/stranger", "receiver") as (
            nodes, spin, guarded):
        trusted, stranger, receiver = nodes
        rejections = RejectionCounter(receiver)
        origins = Origins(receiver, {TOPIC: ("/trusted",)}, rejections)
        got: list[float] = []
        subscription = origins.subscribe(JointState, TOPIC,
                                         lambda m: got.append(m.position[0]), DATA_QOS)
        assert isinstance(subscription, GuardedSubscription)
        guarded.append(subscription)
        good = trusted.create_publisher(JointState, TOPIC, DATA_QOS)
        bad = stranger.create_publisher(JointState, TOPIC, DATA_QOS)
        # The gate's count: the trusted publisher identified, not both publishers matched.
        assert spin(lambda: subscription.get_publisher_count() == 1, 10.0)
        assert spin(lambda: bad.get_subscription_count() == 1, 10.0)
        for i in range(5):
            good.publish(_message(float(i)))
            bad.publish(_message(100.0 + i))
        assert spin(lambda: len(got) == 5 and sum(rejections.counts().values()) == 5, 10.0), (
            got, rejections.counts())
        assert got == [0.0, 1.0, 2.0, 3.0, 4.0]
        assert rejections.counts() == {RejectReason.FOREIGN_PUBLISHER: 5}
        assert spin(lambda: bool(origins.conflicts(TOPIC)), 5.0)
        (conflict,) = origins.conflicts()
        (endpoint,) = [i for i in receiver.get_publishers_info_by_topic(TOPIC)
                       if i.node_name == "stranger"]
        assert (conflict.node, conflict.gid) == ("/elsewhere/stranger",
                                                 bytes(endpoint.endpoint_gid).hex())
        stranger.destroy_publisher(bad)
        assert spin(lambda: not origins.conflicts(), 5.0)  # gone: no conflict


def test_the_taken_gid_is_the_endpoint_gid_the_graph_gives(ros_domain: RosDomain) -> None:
    with _nodes(ros_domain, "sender", "receiver") as ((sender, receiver), spin, guarded):
        gids: list[bytes] = []
        guard = TopicGuard(receiver, TOPIC, ("/nobody",))
        guarded.append(GuardedSubscription(receiver, JointState, guard, lambda m: None,
                                           DATA_QOS, lambda _raw, gid: gids.append(gid)))
        publisher = sender.create_publisher(JointState, TOPIC, DATA_QOS)
        assert spin(lambda: publisher.get_subscription_count() == 1, 10.0)
        publisher.publish(_message(1.0))
        assert spin(lambda: bool(gids), 10.0)
        (info,) = receiver.get_publishers_info_by_topic(TOPIC)
        assert gids == [bytes(info.endpoint_gid)]
