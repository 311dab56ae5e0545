"""Who sent each message of a guarded topic, and the guard that refuses every publisher a node
does not trust (docs/security.md).

A guarded subscription takes its messages itself with their publisher's GID
(:mod:`fwds_sim.ros.take`: rclpy 7.1.6 leaves the GID out), inside a ``Waitable`` the
executor (the EventsExecutor too) wakes as it would a subscription. The publishers a node
trusts are node names the orchestrator gives it (parameter ``sources``); each is pinned to
its one endpoint GID from graph introspection before the node reports ready, so a later
endpoint of the same name is as foreign as any other. Every publisher on a guarded topic that
is not pinned is a :class:`~fwds_sim.wire.origin.Conflict`, polled every
:data:`CONFLICT_POLL` s: a poll reads how many publishers the subscription has matched (rmw's
own count), and lists the topic's publishers from the graph when that count changed, while the
guard is not settled, and every :data:`FULL_REFRESH_POLLS`-th poll (a publisher whose QoS never
matches, or one replaced by another between two polls, leaves the count as it was).
"""

from __future__ import annotations

import datetime
from collections.abc import Callable, Mapping
from typing import Any, Protocol

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.subscription import Subscription
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rclpy.type_support import check_is_valid_msg_type
from rclpy.waitable import NumberOfEntities, Waitable

from fwds_sim.ros.inputs import RejectionCounter
from fwds_sim.ros.take import Taker
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.origin import Conflict

CONFLICT_POLL = 0.25
"""How often (s) a node looks at its guarded topics' publishers: a conflict shows in its
status within this (plus discovery) of the publisher's appearance."""
FULL_REFRESH_POLLS = 8
"""Every this many polls a guard lists its topic's publishers whatever the matched count: a
graph query takes ~0.3 ms in a process of 40 nodes (counting them from the graph as long),
reading the matched count ~2 us, and each node polls each of its guarded topics."""
UNKNOWN_NODE = "?"
"""An endpoint's node while the graph does not name it: DDS discovers an endpoint before the
ROS graph's own discovery says which node it belongs to."""


class MatchedWatch:
    """When a topic's publishers are worth listing from the graph again: its subscription's
    matched count changed since the last listing, or :data:`FULL_REFRESH_POLLS` polls have
    passed since (a publisher whose QoS never matches, or one replaced by another between two
    polls, leaves the count as it was)."""

    def __init__(self) -> None:
        self._count = -1
        """The matched count at the last listing."""
        self._polls = 0
        """Polls since then."""

    def due(self, matched: int, *, force: bool = False) -> bool:
        """One poll with ``matched`` publishers: whether to list them (always with
        ``force``)."""
        self._polls += 1
        if not force and matched == self._count and self._polls < FULL_REFRESH_POLLS:
            return False
        self._count, self._polls = matched, 0
        return True


def node_of(info: TopicEndpointInfo) -> str:
    """An endpoint's node, fully qualified (``/namespace/name``), or :data:`UNKNOWN_NODE`."""
    if info.node_name == "_NODE_NAME_UNKNOWN_":
        return UNKNOWN_NODE
    namespace = info.node_namespace.rstrip("/")
    return f"{namespace}/{info.node_name}"


def gid_hex(gid: bytes) -> str:
    """A GID as its status and the recorder's notes print it."""
    return gid.hex()


def utc_now() -> str:
    """Now, UTC, ISO 8601 to the millisecond (when a conflict or a publisher was seen)."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="milliseconds")


class TopicGuard:
    """One guarded topic of a node: the nodes it trusts to publish it, each pinned to the one
    endpoint GID the graph shows for it (a name with two endpoints is not pinned: both are a
    conflict), and the publishers it does not trust, since when it has seen them."""

    def __init__(self, node: Node, topic: str, trusted: tuple[str, ...]) -> None:
        self._node = node
        self.topic = topic
        self.trusted = trusted
        self.pinned: dict[bytes, str] = {}
        self._foreign: dict[bytes, Conflict] = {}
        self._watch = MatchedWatch()

    def identify(self) -> int:
        """Pin the trusted nodes' endpoints not pinned yet; how many are pinned."""
        if len(self.pinned) < len(self.trusted):
            self._pin(self._node.get_publishers_info_by_topic(self.topic))
        return len(self.pinned)

    def _pin(self, infos: list[TopicEndpointInfo]) -> None:
        for name in set(self.trusted) - set(self.pinned.values()):
            gids = [bytes(i.endpoint_gid) for i in infos if node_of(i) == name]
            if len(gids) == 1:
                self.pinned[gids[0]] = name

    def trusts(self, gid: bytes) -> bool:
        """Whether a message from ``gid`` comes from a trusted, pinned publisher."""
        if gid not in self.pinned:
            self.identify()  # a trusted one may send before the graph has named it
        return gid in self.pinned

    def poll(self, matched: int) -> bool:
        """:meth:`refresh` if the subscription's ``matched`` publishers changed in number since
        the last one, while a trusted node is not pinned or a foreign publisher's node not
        named, and every :data:`FULL_REFRESH_POLLS`-th time; whether the conflicts changed."""
        settled = (set(self.trusted) <= set(self.pinned.values())
                   and all(c.node != UNKNOWN_NODE for c in self._foreign.values()))
        return self._watch.due(matched, force=not settled) and self.refresh()

    def refresh(self) -> bool:
        """Look at the topic's publishers again; whether its conflicts changed."""
        infos = self._node.get_publishers_info_by_topic(self.topic)
        self._pin(infos)
        unpinned = set(self.trusted) - set(self.pinned.values())
        names = [node_of(i) for i in infos]
        seen: dict[bytes, str] = {}
        for info, name in zip(infos, names, strict=True):
            gid = bytes(info.endpoint_gid)
            # Until every trusted node is pinned, one not pinned yet, or an endpoint the graph
            # does not name yet (which may be one), is not foreign, unless the name has two.
            waiting = name in unpinned or (unpinned and name == UNKNOWN_NODE)
            twice = name != UNKNOWN_NODE and names.count(name) > 1
            if gid not in self.pinned and (not waiting or twice):
                seen[gid] = name
        before = {gid: c.node for gid, c in self._foreign.items()}
        self._foreign = {gid: Conflict(self.topic, name, gid_hex(gid),
                                       known.since if (known := self._foreign.get(gid))
                                       else utc_now())
                         for gid, name in seen.items()}
        return {gid: c.node for gid, c in self._foreign.items()} != before

    def describe(self, gid: bytes) -> str:
        """A foreign publisher's node (as far as the guard knows it) and GID."""
        known = self._foreign.get(gid)
        return f"{known.node if known else UNKNOWN_NODE} (gid {gid_hex(gid)})"

    @property
    def conflicts(self) -> tuple[Conflict, ...]:
        """The publishers on the topic the node does not trust, oldest first."""
        return tuple(sorted(self._foreign.values(), key=lambda c: c.since))


class Matched(Protocol):
    """What the start gate needs of a subscription."""

    @property
    def topic_name(self) -> str: ...

    def get_publisher_count(self) -> int: ...


Foreign = Callable[[bytes, bytes], None]
"""What becomes of a message from a publisher not trusted: called with its CDR and GID."""


class GuardedSubscription(Waitable):
    """A subscription whose messages are taken with their publisher's GID: those of a trusted
    publisher go to ``callback`` (the message, or its CDR if ``raw``), the others to
    ``foreign``. Its publisher count is that of the trusted publishers identified, so a start
    gate waits until they are."""

    def __init__(self, node: Node, msg_type: Any, guard: TopicGuard,
                 callback: Callable[[Any], None], qos: QoSProfile, foreign: Foreign,
                 raw: bool = False, event_callbacks: SubscriptionEventCallbacks | None = None
                 ) -> None:
        # rclpy leaves these untyped.
        super().__init__(node.default_callback_group)  # type: ignore[no-untyped-call]
        self._node = node
        check_is_valid_msg_type(msg_type)  # type: ignore[no-untyped-call]  # its type support
        with node.handle:
            self._handle = _rclpy.Subscription(
                node.handle, msg_type, guard.topic,
                qos.get_c_qos_profile())  # type: ignore[no-untyped-call]
        self._msg_type = None if raw else msg_type
        self._guard = guard
        self._callback = callback
        self._foreign = foreign
        self._taker = Taker()
        self._index = 0
        # The QoS events (a deadline) as rclpy's own subscription would have them.
        self.event_handlers = (event_callbacks or SubscriptionEventCallbacks()
                               ).create_event_handlers(node.default_callback_group,
                                                       self._handle, guard.topic)
        for handler in self.event_handlers:
            node.add_waitable(handler)
        node.add_waitable(self)

    @property
    def topic_name(self) -> str:
        return self._guard.topic

    def destroy(self) -> None:
        """Leave the node and free the subscription now: left to the garbage collector, it
        would be freed whenever a cycle is collected, after its context is gone, or in a
        forked child, where that crashes."""
        for handler in (*self.event_handlers, self):
            self._node.remove_waitable(handler)
        for handler in self.event_handlers:
            handler.destroy()  # type: ignore[no-untyped-call]
        self._handle.destroy_when_not_in_use()

    @property
    def guard(self) -> TopicGuard:
        """Who the subscription trusts."""
        return self._guard

    def get_publisher_count(self) -> int:
        """The trusted publishers identified (and pinned) so far."""
        return self._guard.identify()

    def matched(self) -> int:
        """The publishers DDS has matched the subscription with, trusted or not."""
        with self._handle:
            return int(self._handle.get_publisher_count())

    def get_num_entities(self) -> NumberOfEntities:
        return NumberOfEntities(1)  # type: ignore[no-untyped-call]  # one subscription

    def add_to_wait_set(self, wait_set: Any) -> None:
        self._index = wait_set.add_subscription(self._handle)

    def is_ready(self, wait_set: Any) -> bool:
        return bool(wait_set.is_ready("subscription", self._index))

    def take_data(self) -> tuple[bytes, bytes] | None:
        return self._taker.take(self._handle)

    async def execute(self, taken: tuple[bytes, bytes] | None) -> None:
        if taken is None:
            return
        payload, gid = taken
        if not self._guard.trusts(gid):
            self._foreign(payload, gid)
            return
        self._callback(payload if self._msg_type is None
                       else deserialize_message(payload, self._msg_type))


class Origins:
    """A node's guarded inputs: ``sources`` maps each guarded topic to the nodes trusted to
    publish it (:attr:`fwds_sim.ros.params.Common.sources`); :meth:`subscribe` makes a
    guarded subscription for those and a plain one for the rest. ``on_change`` is called when
    a conflict appears or goes (the node may publish its status at once)."""

    def __init__(self, node: Node, sources: Mapping[str, tuple[str, ...]],
                 rejections: RejectionCounter, on_change: Callable[[], None] | None = None
                 ) -> None:
        self._node = node
        self._sources = sources
        self._rejections = rejections
        self._on_change = on_change
        self._guards: dict[str, TopicGuard] = {}
        self._guarded: list[GuardedSubscription] = []

    def subscribe(self, msg_type: Any, topic: str, callback: Callable[[Any], None],
                  qos: QoSProfile, *, raw: bool = False,
                  event_callbacks: SubscriptionEventCallbacks | None = None
                  ) -> Subscription | GuardedSubscription:
        """A subscription to ``topic``: guarded if ``sources`` names it."""
        trusted = self._sources.get(topic)
        if trusted is None:
            return self._node.create_subscription(msg_type, topic, callback, qos, raw=raw,
                                                  event_callbacks=event_callbacks)
        if not self._guards:
            self._node.create_timer(CONFLICT_POLL, self._refresh)
        guard = self._guards[topic] = TopicGuard(self._node, topic, trusted)

        def refuse(_payload: bytes, gid: bytes) -> None:
            self._rejections.reject(topic, BadMessageError(
                RejectReason.FOREIGN_PUBLISHER,
                f"from {guard.describe(gid)}, not from the trusted {', '.join(trusted)}"))

        subscription = GuardedSubscription(self._node, msg_type, guard, callback, qos, refuse,
                                           raw, event_callbacks)
        self._guarded.append(subscription)
        return subscription

    def destroy(self) -> None:
        """Free the guarded subscriptions (:meth:`GuardedSubscription.destroy`)."""
        for subscription in self._guarded:
            subscription.destroy()
        self._guarded.clear()

    def conflicts(self, topic: str | None = None) -> tuple[Conflict, ...]:
        """The conflicts on ``topic`` (None: on every guarded topic)."""
        return tuple(c for name, guard in self._guards.items() if topic in (None, name)
                     for c in guard.conflicts)

    def _refresh(self) -> None:
        changed = [sub.guard for sub in self._guarded if sub.guard.poll(sub.matched())]
        for guard in changed:
            conflicts = guard.conflicts
            logger = self._node.get_logger()  # type: ignore[no-untyped-call]
            if conflicts:
                logger.warning(f"publisher conflict: {'; '.join(c.text() for c in conflicts)}")
            else:
                logger.info(f"publisher conflict on {guard.topic} is over")
        if changed and self._on_change is not None:
            self._on_change()


class GuardedNode(Node):
    """A node with guarded inputs (:meth:`guard_inputs`), freed with the node."""

    _guarded_inputs: Origins | None = None

    def guard_inputs(self, sources: Mapping[str, tuple[str, ...]],
                     rejections: RejectionCounter,
                     on_change: Callable[[], None] | None = None) -> Origins:
        """The node's :class:`Origins`, to make its subscriptions with."""
        self._guarded_inputs = Origins(self, sources, rejections, on_change)
        return self._guarded_inputs

    def destroy_node(self) -> None:
        if self._guarded_inputs is not None:
            self._guarded_inputs.destroy()
        super().destroy_node()  # type: ignore[no-untyped-call]
