"""A guarded subscription over DDS (:mod:`fwds_sim.ros.take`, :mod:`fwds_sim.ros.origin`):
each message comes with its publisher's GID, the one graph introspection gives the endpoint,
and only the trusted node's messages reach the callback."""

from __future__ import annotations

import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState

from fwds_sim.ros.inputs import RejectionCounter
from fwds_sim.ros.origin import GuardedSubscription, Origins, TopicGuard
from fwds_sim.ros.qos import DATA_QOS
from fwds_sim.wire.errors import RejectReason
from tests.support.ros_support import Probe, RosDomain

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]

TOPIC = "/guarded"


def _message(position: float) -> JointState:
    return JointState(name=["j"], position=[position])


def test_only_the_trusted_publishers_messages_pass_and_the_other_is_a_conflict(
        probe: Probe, ros_domain: RosDomain) -> None:
    trusted = Node("trusted", context=ros_domain.context)
    stranger = Node("stranger", namespace="/elsewhere", context=ros_domain.context)
    receiver = Node("receiver", context=ros_domain.context)
    for node in (trusted, stranger, receiver):
        probe.add(node)
    rejections = RejectionCounter(receiver)
    origins = Origins(receiver, {TOPIC: ("/trusted",)}, rejections)
    got: list[float] = []
    subscription = origins.subscribe(JointState, TOPIC, lambda m: got.append(m.position[0]),
                                     DATA_QOS)
    assert isinstance(subscription, GuardedSubscription)
    good = trusted.create_publisher(JointState, TOPIC, DATA_QOS)
    bad = stranger.create_publisher(JointState, TOPIC, DATA_QOS)
    # The gate's count: the trusted publisher identified, not both publishers matched.
    assert probe.spin_until(lambda: subscription.get_publisher_count() == 1, 10.0)
    probe.wait_for_subscribers(bad, 1)
    for i in range(5):
        good.publish(_message(float(i)))
        bad.publish(_message(100.0 + i))
    assert probe.spin_until(lambda: len(got) == 5 and sum(rejections.counts().values()) == 5,
                            10.0), (got, rejections.counts())
    assert got == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert rejections.counts() == {RejectReason.FOREIGN_PUBLISHER: 5}
    assert probe.spin_until(lambda: bool(origins.conflicts(TOPIC)), 5.0)
    (conflict,) = origins.conflicts()
    (endpoint,) = [i for i in receiver.get_publishers_info_by_topic(TOPIC)
                   if i.node_name == "stranger"]
    assert (conflict.node, conflict.gid) == ("/elsewhere/stranger",
                                             bytes(endpoint.endpoint_gid).hex())
    stranger.destroy_publisher(bad)
    assert probe.spin_until(lambda: not origins.conflicts(), 5.0)  # gone: no conflict
    origins.destroy()
    for node in (trusted, stranger, receiver):
        node.destroy_node()  # type: ignore[no-untyped-call]


def test_the_taken_gid_is_the_endpoint_gid_the_graph_gives(probe: Probe,
                                                            ros_domain: RosDomain) -> None:
    sender = Node("sender", context=ros_domain.context)
    receiver = Node("receiver", context=ros_domain.context)
    for node in (sender, receiver):
        probe.add(node)
    gids: list[bytes] = []
    guard = TopicGuard(receiver, TOPIC, ("/nobody",))
    subscription = GuardedSubscription(receiver, JointState, guard, lambda m: None, DATA_QOS,
                                       lambda _raw, gid: gids.append(gid))
    publisher = sender.create_publisher(JointState, TOPIC, DATA_QOS)
    probe.wait_for_subscribers(publisher, 1)
    publisher.publish(_message(1.0))
    assert probe.spin_until(lambda: bool(gids), 10.0)
    (info,) = receiver.get_publishers_info_by_topic(TOPIC)
    assert gids == [bytes(info.endpoint_gid)]
    subscription.destroy()
    for node in (sender, receiver):
        node.destroy_node()  # type: ignore[no-untyped-call]
