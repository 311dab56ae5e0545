"""Recording any list of topics into a new bag over DDS (rosbag2 version 9, MCAP, no
compression): one raw subscription per topic, each message's CDR bytes written as it arrives
at its log time (the receive time unless told otherwise), each topic with the QoS its
publishers offer, and the open chunk handed to the OS every :data:`FLUSH_PERIOD`, so a
recorder that dies loses little. ``fwds recontrol`` and the replay tests use it directly;
the run's recorder (:mod:`fwds_bringup.dds.recorder`) builds on it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import rclpy
import yaml
from rclpy.context import Context
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter

from fwds_bringup.bag.format import definition
from fwds_bringup.bag.keys import PUBLISHERS_KEY
from fwds_bringup.dds.session import message_class
from fwds_bringup.launch.graph import RECORDER, Topic
from fwds_sim.ros.origin import (
    GuardedSubscription,
    MatchedWatch,
    TopicGuard,
    gid_hex,
    node_of,
    utc_now,
)
from fwds_sim.ros.qos import PROFILES
from fwds_sim.wire.contract import PARAMETER_EVENTS_TOPIC
from fwds_sim.wire.origin import PublisherNote
from fwds_sim.wire.time import NS_PER_S

QUIET_TIME = 0.3
"""Lockstep: after the last command, wait until nothing has arrived for this long (s) ..."""
DRAIN_LIMIT = 3.0
"""... but no longer than this (s), so in-flight messages of the last step are recorded."""


SLICE = 0.05
"""Longest time (s) spent inside the executor between two checks of the shell."""


FLUSH_PERIOD = 0.2
"""Longest wall time (s) a received message waits in memory before it is in the bag file: the
MCAP writer collects messages into chunks of 1 MiB (about 0.5 s of a lockstep run, 1.6 s of a
realtime one), and a recorder that dies (SIGKILL, a crash in rclpy) loses its open chunk."""


PUBLISHER_POLL = 0.25
"""How often (s) the run's recorder looks at every topic's publishers (:class:`PublisherLog`)."""


class Every:
    """Due at most once every ``period`` (s) of monotonic time; first after ``period`` or, with
    ``now``, at once."""

    def __init__(self, period: float, *, now: bool = False) -> None:
        self._period = period
        self._next = time.monotonic() + (0.0 if now else period)

    def due(self) -> bool:
        """Whether the period is up; if so, the next one starts now."""
        now = time.monotonic()
        if now < self._next:
            return False
        self._next = now + self._period
        return True


class PublisherLog:
    """Every publisher that appears on the recorded topics, as the graph shows it (looked at
    every :data:`PUBLISHER_POLL` s): its node, GID, first and last sight, and whether the run
    started it (``expected``: topic -> the nodes, fully qualified, that publish it).

    A poll lists a topic's publishers from the graph when its
    :class:`~fwds_sim.ros.origin.MatchedWatch` says so (the publishers its subscription
    matched, ``matched(topic)``, changed in number, or the watch's full-refresh poll has come);
    the publishers of another topic are seen again as they were (a graph query is ~0.3 ms with
    dozens of nodes, and a run has three topics a robot)."""

    def __init__(self, node: Node, topics: Sequence[str],
                 expected: Mapping[str, Sequence[str]], matched: Callable[[str], int]) -> None:
        self._node = node
        self._topics = topics
        self._expected = expected
        self._matched = matched
        self._seen: dict[tuple[str, bytes], PublisherNote] = {}
        self._watches = {topic: MatchedWatch() for topic in topics}
        self._listed: dict[str, list[tuple[str, bytes]]] = {}
        """Each topic's publishers at its last listing."""
        self._poll = Every(PUBLISHER_POLL, now=True)

    def poll(self, *, now: bool = False) -> None:
        """Look at the publishers if the period is up (or, all of them, ``now``)."""
        if not (self._poll.due() or now):
            return
        seen_at = utc_now()
        for topic in self._topics:
            if not self._watches[topic].due(self._matched(topic), force=now):
                for key in self._listed[topic]:
                    self._seen[key] = replace(self._seen[key], last_seen=seen_at)
                continue
            keys = []
            for info in self._node.get_publishers_info_by_topic(topic):
                key = (topic, bytes(info.endpoint_gid))
                note = self._seen.get(key)
                node = node_of(info)
                self._seen[key] = PublisherNote(
                    topic, node, gid_hex(key[1]), note.first_seen if note else seen_at,
                    seen_at, node in self._expected.get(topic, ()))
                keys.append(key)
            self._listed[topic] = keys

    def yaml(self) -> str:
        """The notes as the bag's metadata holds them (:data:`PUBLISHERS_KEY`)."""
        return yaml.safe_dump([note.record() for note in self._seen.values()],
                              sort_keys=False)


def _qos_time(nanoseconds: int) -> QosTime:
    sec, nsec = divmod(nanoseconds, NS_PER_S)
    return QosTime(sec=sec, nsec=nsec)


def offered_qos(profile: QoSProfile) -> Qos:
    """A publisher's QoS as rosbag2 metadata records it."""
    return Qos(QosHistory[profile.history.name], profile.depth,
               QosReliability[profile.reliability.name], QosDurability[profile.durability.name],
               _qos_time(profile.deadline.nanoseconds), _qos_time(profile.lifespan.nanoseconds),
               QosLiveliness[profile.liveliness.name],
               _qos_time(profile.liveliness_lease_duration.nanoseconds),
               profile.avoid_ros_namespace_conventions)


LogTime = Callable[[Topic, bytes, int], int | None]
"""A message's log time (ns) from its topic, CDR bytes and receive time (ns since the epoch);
None: not known yet, the caller writes the message later (:meth:`BagRecorder.write`)."""


OnMessage = Callable[[Topic, bytes, int], None]
"""Called with each message (topic, CDR bytes, receive time in ns) once it is written (or
left to the caller to write)."""


Tee = Callable[[str, int, bytes], None]
"""Handed each message the bag gets, as it is written (topic, log time in ns, CDR bytes): the
live server of ``fwds run --live``."""


def receive_time(_topic: Topic, _raw: bytes, received_ns: int) -> int:
    """The default log time: when the message arrived (ns since the epoch)."""
    return received_ns


class BagRecorder:
    """A node of its own (own rclpy context in ``domain_id``) recording ``topics`` into a new
    bag (rosbag2 version 9, MCAP): one raw subscription per topic, the CDR bytes written as
    they arrive at ``log_time``, each topic with the QoS its publishers offer. Use as a context
    manager: leaving it leaves DDS and closes the bag.

    A topic's bag connection (with the offered QoS) is made between two spins once its
    subscription has matched ``publishers[topic]`` publishers (default 1), else at its first
    message: made at the first message it cost about 2 ms, during which the messages behind
    it waited, and at receive times that showed as 20-30 ms of lag over a replay's first
    messages. The message definitions are generated up front for the same reason."""

    def __init__(self, topics: Sequence[Topic], bag: Path, domain_id: int, *,
                 node_name: str = RECORDER, custom_data: Mapping[str, str] | None = None,
                 log_time: LogTime = receive_time, on_message: OnMessage | None = None,
                 publishers: Mapping[str, int] | None = None,
                 expected_publishers: Mapping[str, Sequence[str]] | None = None,
                 trusted: Mapping[str, tuple[str, ...]] | None = None,
                 foreign_log_time: LogTime | None = None, tee: Tee | None = None) -> None:
        self.bag = bag
        self._tee = tee
        self._pending = {topic.name: (topic, max((publishers or {}).get(topic.name, 1), 1))
                         for topic in topics}
        """Topics without a connection yet, with the publishers to wait for."""
        self.messages = 0
        self.created_at = time.monotonic()
        self.last_arrival = self.created_at
        """Monotonic time (s) of the last message received (or of the creation)."""
        self._log_time = log_time
        self._on_message = on_message
        self._connections: dict[str, Connection] = {}
        for topic in topics:  # made up front: at a first message it would hold the rest back
            definition(topic.msgtype)
        self._closed = False
        self._flush = Every(FLUSH_PERIOD)
        self._context = Context()
        rclpy.init(context=self._context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node = Node(node_name, context=self._context)
            self._executor = EventsExecutor(context=self._context)
            self._executor.add_node(self.node)
            self._foreign_log_time = foreign_log_time or log_time
            self.subscriptions = {topic.name: self._subscribe(topic, (trusted or {}).get(
                topic.name)) for topic in topics}
            # Every node publishes parameter events (this one too): no run's authority.
            self._publishers = None if expected_publishers is None else PublisherLog(
                self.node, [topic.name for topic in topics
                            if topic.name != PARAMETER_EVENTS_TOPIC], expected_publishers,
                self._matched)
            self._writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
            for key, value in (custom_data or {}).items():
                self._writer.set_custom_data(key, value)
            self._writer.open()
        except BaseException:
            self._context.try_shutdown()
            raise

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Leave DDS and close the bag (idempotent)."""
        if self._closed:
            return
        self._closed = True
        # The bag first: tearing DDS down can crash the process (rclpy's EventsExecutor, seen
        # once in some twenty runs as a segfault in destroy_node), and must not cost the bag.
        try:
            try:
                if self._publishers is not None:
                    self._publishers.poll(now=True)
                    self._writer.set_custom_data(PUBLISHERS_KEY, self._publishers.yaml())
            finally:
                self._writer.close()
        finally:
            self._executor.shutdown()
            for subscription in self.subscriptions.values():
                if isinstance(subscription, GuardedSubscription):
                    subscription.destroy()  # the node does not know it
            self.node.destroy_node()  # type: ignore[no-untyped-call]
            self._context.try_shutdown()

    def _matched(self, topic: str) -> int:
        """The publishers DDS matched ``topic``'s subscription with."""
        subscription = self.subscriptions[topic]
        if isinstance(subscription, GuardedSubscription):
            return subscription.matched()
        return subscription.get_publisher_count()

    def spin(self, seconds: float) -> None:
        """Handle what arrives for up to ``seconds`` (s); at most every :data:`FLUSH_PERIOD`,
        put what has been written into the file."""
        if self._pending:
            self._connect_matched()
        self._executor.spin_once(timeout_sec=seconds)
        if self._publishers is not None:
            self._publishers.poll()
        if self._flush.due():
            self.flush()

    def flush(self) -> None:
        """Close the MCAP chunk being collected and hand the file's buffer to the OS: what was
        written so far survives this process's death (a bag cut short is read up to its last
        whole chunk)."""
        storage = self._writer.storage
        assert isinstance(storage, McapWriter)  # the MCAP storage plugin, opened
        if storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()

    def _connect_matched(self) -> None:
        for name, (topic, count) in list(self._pending.items()):
            if self.subscriptions[name].get_publisher_count() >= count:
                self._connection(topic)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Spin in :data:`SLICE` slices until ``done()`` or ``timeout`` (s); whether done."""
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() >= end:
                return False
            self.spin(SLICE)
        return True

    def drain(self, quiet: float = QUIET_TIME, limit: float = DRAIN_LIMIT) -> None:
        """Record what is still in flight: until nothing has arrived for ``quiet`` (s), but
        no longer than ``limit`` (s)."""
        end = time.monotonic() + limit
        while time.monotonic() < end and time.monotonic() - self.last_arrival < quiet:
            self.spin(SLICE)

    def write(self, topic: Topic, log_ns: int, raw: bytes) -> None:
        """Write ``raw`` on ``topic`` at ``log_ns`` (also for what this process publishes)."""
        self._writer.write(self._connection(topic), log_ns, raw)
        self.messages += 1
        if self._tee is not None:
            self._tee(topic.name, log_ns, raw)

    def _connection(self, topic: Topic) -> Connection:
        connection = self._connections.get(topic.name)
        if connection is None:
            # Asked once per topic, once its publishers are matched (or at its first message).
            offered = [offered_qos(info.qos_profile)
                       for info in self.node.get_publishers_info_by_topic(topic.name)]
            msgdef, digest = definition(topic.msgtype)
            connection = self._writer.add_connection(topic.name, topic.msgtype, msgdef=msgdef,
                                                     rihs01=digest,
                                                     offered_qos_profiles=offered)
            self._connections[topic.name] = connection
            self._pending.pop(topic.name, None)
        return connection

    def _subscribe(self, topic: Topic, trusted: tuple[str, ...] | None
                   ) -> Subscription | GuardedSubscription:
        """A raw subscription to ``topic``; with ``trusted`` publishers, a guarded one: the
        others' messages are recorded too (at ``foreign_log_time``), but not handed on."""
        msg_type, qos = message_class(topic.msgtype), PROFILES[topic.qos]
        if trusted is None:
            return self.node.create_subscription(msg_type, topic.name, self._handler(topic),
                                                 qos, raw=True)
        return GuardedSubscription(self.node, msg_type, TopicGuard(self.node, topic.name,
                                                                   trusted),
                                   self._handler(topic), qos, self._foreign(topic), raw=True)

    def _foreign(self, topic: Topic) -> Callable[[bytes, bytes], None]:
        def on_foreign(raw: bytes, _gid: bytes) -> None:
            received = time.time_ns()
            self.last_arrival = time.monotonic()
            log_ns = self._foreign_log_time(topic, raw, received)
            self.write(topic, received if log_ns is None else log_ns, raw)

        return on_foreign

    def _handler(self, topic: Topic) -> Callable[[bytes], None]:
        def on_message(raw: bytes) -> None:
            received = time.time_ns()
            self.last_arrival = time.monotonic()
            log_ns = self._log_time(topic, raw, received)
            if log_ns is not None:
                self.write(topic, log_ns, raw)
            if self._on_message is not None:
                self._on_message(topic, raw, received)

        return on_message
