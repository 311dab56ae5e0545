"""The guard of a node's guarded topics (:mod:`fwds_sim.ros.origin`) over a graph that the
test writes: which endpoints it pins, which are conflicts, which messages it trusts."""

from __future__ import annotations

from typing import Any, cast

import pytest
from rclpy.node import Node

from fwds_sim.ros.origin import FULL_REFRESH_POLLS, TopicGuard, node_of
from fwds_sim.wire.origin import Conflict, PublisherNote, conflict_values, parse_conflicts
from tests.support.graph_support import Endpoint

TOPIC = "/formation/leader_posture"
DRIVER = "/leader_driver"


class _Graph:
    """A node's view of the graph: the publishers of each topic, as the test sets them."""

    def __init__(self) -> None:
        self.publishers: list[Endpoint] = []
        self.listed = 0
        """How often the publishers were listed."""

    def get_publishers_info_by_topic(self, topic: str) -> list[Endpoint]:
        assert topic == TOPIC
        self.listed += 1
        return list(self.publishers)

    def add(self, name: str, gid: int, namespace: str = "/") -> bytes:
        self.publishers.append(Endpoint(name, namespace, [gid] * 16))
        return bytes([gid] * 16)


def _guard(graph: _Graph, *trusted: str) -> TopicGuard:
    return TopicGuard(cast(Node, graph), TOPIC, trusted or (DRIVER,))


def test_the_trusted_node_is_pinned_to_its_endpoint_and_a_later_namesake_is_foreign() -> None:
    graph = _Graph()
    guard = _guard(graph)
    assert guard.identify() == 0  # not discovered yet: the start gate waits
    driver = graph.add("leader_driver", 1)
    assert guard.identify() == 1 and guard.trusts(driver)
    namesake = graph.add("leader_driver", 2)  # a second copy started by mistake
    stranger = graph.add("intruder", 3, "/evil")
    assert guard.refresh()
    assert not guard.trusts(namesake) and not guard.trusts(stranger)
    assert {(c.node, c.gid) for c in guard.conflicts} == {
        (DRIVER, namesake.hex()), ("/evil/intruder", stranger.hex())}
    assert "/evil/intruder" in guard.describe(stranger)
    graph.publishers = graph.publishers[:1]  # both gone
    assert guard.refresh() and guard.conflicts == ()
    assert not guard.refresh()  # nothing changed since


def test_two_endpoints_of_the_trusted_name_pin_neither_and_both_are_conflicts() -> None:
    graph = _Graph()
    first, second = graph.add("leader_driver", 1), graph.add("leader_driver", 2)
    guard = _guard(graph)
    assert guard.identify() == 0
    assert not guard.trusts(first) and not guard.trusts(second)
    guard.refresh()
    assert len(guard.conflicts) == 2


def test_a_message_before_the_graph_names_its_sender_is_trusted_once_it_does() -> None:
    graph = _Graph()
    guard = _guard(graph)
    early = bytes([7] * 16)
    assert not guard.trusts(early)
    graph.add("leader_driver", 7)
    assert guard.trusts(early)  # looked again on the unknown GID


def test_a_trusted_node_not_pinned_yet_is_not_a_conflict() -> None:
    graph = _Graph()
    guard = _guard(graph, DRIVER, "/fwds_recorder")
    graph.add("leader_driver", 1)
    assert not guard.refresh() and guard.conflicts == ()
    assert guard.identify() == 1


def test_an_unnamed_endpoint_is_a_conflict_only_once_the_trusted_node_is_pinned() -> None:
    graph = _Graph()
    guard = _guard(graph)
    unnamed = graph.add("_NODE_NAME_UNKNOWN_", 4, "_NODE_NAMESPACE_UNKNOWN_")
    assert not guard.refresh()  # it may be the driver, its name not discovered yet
    graph.add("leader_driver", 1)
    assert guard.refresh()  # the driver is pinned: the unnamed one is someone else
    (conflict,) = guard.conflicts
    assert (conflict.node, conflict.gid) == ("?", unnamed.hex())
    graph.publishers[0] = Endpoint("intruder", "/", [4] * 16)  # the graph names it
    assert guard.refresh()
    (named,) = guard.conflicts
    assert (named.node, named.since) == ("/intruder", conflict.since)


def test_a_poll_lists_the_publishers_only_when_their_count_changes_once_settled() -> None:
    graph = _Graph()
    guard = _guard(graph)
    graph.add("leader_driver", 1)
    assert not guard.poll(1) and guard.identify() == 1
    listed = graph.listed
    assert not guard.poll(1) and graph.listed == listed  # settled, the same count
    stranger = graph.add("intruder", 3)
    assert guard.poll(2) and {c.gid for c in guard.conflicts} == {stranger.hex()}
    graph.publishers.pop()
    assert guard.poll(1) and guard.conflicts == ()


@pytest.mark.parametrize("matched", [1, 2], ids=["replaced", "never matching"])
def test_a_poll_finds_a_publisher_the_count_misses_within_the_full_refresh(matched: int
                                                                           ) -> None:
    graph = _Graph()
    guard = _guard(graph)
    graph.add("leader_driver", 1)
    guard.poll(matched)
    if matched == 1:  # the driver restarted between two polls: a new GID
        graph.publishers[0] = Endpoint("leader_driver", "/", [2] * 16)
    else:  # another one, whose QoS the subscription does not match
        graph.add("intruder", 3)
    found = [guard.poll(matched) for _ in range(FULL_REFRESH_POLLS)]
    assert found == [False] * (FULL_REFRESH_POLLS - 1) + [True]
    assert len(guard.conflicts) == 1


def test_a_poll_keeps_looking_while_a_foreign_publisher_is_not_named() -> None:
    graph = _Graph()
    guard = _guard(graph)
    graph.add("leader_driver", 1)
    graph.add("_NODE_NAME_UNKNOWN_", 4, "_NODE_NAMESPACE_UNKNOWN_")
    assert guard.poll(2)
    graph.publishers[1] = Endpoint("intruder", "/", [4] * 16)  # the graph names it
    assert guard.poll(2) and guard.conflicts[0].node == "/intruder"


def test_nodes_are_named_with_their_namespace() -> None:
    assert node_of(cast(Any, Endpoint("car", "/fleet", []))) == "/fleet/car"
    assert node_of(cast(Any, Endpoint("car", "/", []))) == "/car"


def test_conflicts_say_who_and_since_when_in_one_value_and_read_back() -> None:
    conflicts = (Conflict(TOPIC, "/a", "01", "2026-12-18T00:00:00.000+00:00"),
                 Conflict("/clock", "?", "02", "2026-12-18T00:00:01.000+00:00"))
    values = dict(conflict_values(conflicts))
    assert parse_conflicts(values) == conflicts
    assert conflict_values(()) == [] and parse_conflicts({}) == ()


def test_a_publisher_note_records_every_field() -> None:
    note = PublisherNote(TOPIC, "/intruder", "ff", "t0", "t1", expected=False)
    assert note.record() == {"topic": TOPIC, "node": "/intruder", "gid": "ff",
                             "first_seen": "t0", "last_seen": "t1", "expected": False}
