"""``fwds replay BAG``: re-publish a recorded bag over loopback DDS with its original timing.

Two halves. The planning (:func:`read_bag`, :func:`plan_replay`, :func:`timeline`) is pure
and rclpy-free: which messages go out, on which (remapped) topic, with which QoS, and when,
after the topic filters, the start offset and the rate. The shell (:func:`play`) owns DDS:
one publisher per topic of the message type the bag names, raw CDR bytes published as
recorded, a short bounded wait for subscribers already present, pause on a terminal, and a
clean stop on Ctrl-C or SIGTERM.

Times: a message goes out ``(log_time - start) / rate`` seconds of wall time after the
replay's start, where ``start`` is the bag's first log time plus the start offset (bag
seconds). With ``--clock`` a ``/clock`` tick at each distinct log time precedes the messages
logged then (the bag's own ``/clock`` is left out), so nodes on ``use_sim_time`` follow it.
"""

from __future__ import annotations

import importlib
import itertools
import os
import select
import sys
import termios
import time
import tty
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    QosDurability,
    QosHistory,
    QosReliability,
)
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.dds_env import MAX_DOMAIN_ID, check_confined
from fwds_bringup.run_data import BagError
from fwds_kinematics.contract import CLOCK_TOPIC
from fwds_kinematics.errors import ConfigError

if TYPE_CHECKING:
    from fwds_bringup.recorder import StopRequest

CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
DEFAULT_DEPTH = 100
"""Keep-last depth of a topic whose recorded QoS gives none (the project's data QoS)."""
MATCH_TIMEOUT = 3.0
"""Longest wait (s) for the publishers to match subscribers before the first message:
discovery takes 0.1 s or about 2 s here (DESIGN.md)."""
MATCH_SETTLE = 0.5
"""Wait (s) after the publishers have matched, before the first message. A reader drops what
a writer sends before the reader's own side of the match is done, and that side cannot be
seen from here; the start gate measured it trailing by up to 0.3 s (docs/dds_stack.md)."""
ACK_TIMEOUT = 1.0
"""Longest wait (s), after the last message, for the subscribers to acknowledge what was
published (all publishers together)."""
SLICE = 0.05
"""Longest sleep (s) between two checks for a stop or a key press."""

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_NS = 1_000_000_000


@dataclass(frozen=True)
class TopicQos:
    """The QoS a replayed topic's publisher offers."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = DEFAULT_DEPTH


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag: name, ``pkg/msg/Type``, the QoS to offer, message count."""

    name: str
    msgtype: str
    qos: TopicQos
    count: int


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: topic, log time (ns), CDR bytes."""

    topic: str
    log_ns: int
    raw: bytes


@dataclass(frozen=True)
class Bag:
    """A bag read into memory, messages in log-time order; times in ns."""

    path: Path
    topics: tuple[BagTopic, ...]
    messages: tuple[BagMessage, ...]
    start_ns: int
    end_ns: int
    """Log time of the last message."""
    custom_data: Mapping[str, str] = field(default_factory=dict)
    """The metadata's ``custom_data`` (the scenario of a bag of ``fwds``, see sim_bag)."""


@dataclass(frozen=True)
class ReplayOptions:
    """What to replay and how (the command's options)."""

    rate: float = 1.0
    """Speed factor: 2 plays twice as fast."""
    loop: bool = False
    topics: tuple[str, ...] = ()
    """Only these topics (bag names; empty: all)."""
    exclude: tuple[str, ...] = ()
    """Not these topics (bag names)."""
    start_offset: float = 0.0
    """Bag seconds skipped from the bag's start."""
    clock: bool = False
    remaps: tuple[tuple[str, str], ...] = ()
    """(bag name, published name) pairs."""


@dataclass(frozen=True)
class Scheduled:
    """A message of the plan: wall time ``at`` (s from the replay's start) and its bag time."""

    at: float
    topic: str
    """The published (remapped) name."""
    raw: bytes
    bag_ns: int


@dataclass(frozen=True)
class ReplayPlan:
    """One pass of a replay: the publishers to create and the messages in order."""

    topics: tuple[BagTopic, ...]
    """Published names, each with the type and QoS of its bag topic."""
    messages: tuple[Scheduled, ...]
    period: float
    """Wall time (s) of one pass: from the start to the last message."""


def _qos(connections: Sequence[Connection]) -> TopicQos:
    """The QoS to offer for a topic recorded from ``connections``' publishers.

    The strongest any of them offered: a reliable, transient-local writer also matches
    best-effort and volatile readers, so no subscriber of the original run is left out.
    """
    profiles = [p for c in connections if isinstance(c.ext, ConnectionExtRosbag2)
                for p in c.ext.offered_qos_profiles]
    if not profiles:
        return TopicQos()
    depths = [p.depth for p in profiles if p.history is QosHistory.KEEP_LAST and p.depth > 0]
    return TopicQos(
        reliable=any(p.reliability is not QosReliability.BEST_EFFORT for p in profiles),
        transient_local=any(p.durability is QosDurability.TRANSIENT_LOCAL for p in profiles),
        depth=max(depths, default=DEFAULT_DEPTH))


def _information(document: object) -> Mapping[str, Any]:
    """The bag information of a rosbag2 metadata document, with or without its root key."""
    if isinstance(document, dict):
        inner = document.get("rosbag2_bagfile_information", document)
        if isinstance(inner, dict):
            return inner
    return {}


def read_custom_data(path: Path) -> dict[str, str]:
    """The ``custom_data`` of the bag at ``path``: from ``metadata.yaml`` of a rosbag2
    directory, or from the ``rosbag2`` metadata record rosbag2 writes into a bare ``.mcap``
    file; empty if there is none. Raises :class:`BagError` if it cannot be read."""
    try:
        if path.is_dir():
            information = _information(
                yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8")))
        else:
            with path.open("rb") as stream:
                records = [m.metadata.get("serialized_metadata", "")
                           for m in make_reader(stream).iter_metadata() if m.name == "rosbag2"]
            information = _information(yaml.safe_load(records[0])) if records else {}
    except (OSError, yaml.YAMLError, McapError, ValueError) as error:
        raise BagError(path, f"cannot read the bag's metadata: {error}") from error
    custom = information.get("custom_data") or {}
    return {str(key): str(value) for key, value in custom.items()} if isinstance(
        custom, dict) else {}


def read_bag(path: Path) -> Bag:
    """Read the rosbag2 directory or bare ``.mcap`` file at ``path`` into memory, with its
    ``custom_data``.

    Raises :class:`BagError` if it is missing, damaged or holds a topic under two types.
    """
    if not path.exists():
        raise BagError(path, "no such bag")
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise BagError(path, "no metadata.yaml: not a rosbag2 bag, or its writer was killed "
                             "before closing it")
    if path.is_file() and path.suffix != ".mcap":
        raise BagError(path, "expected a rosbag2 directory or an .mcap file")
    try:
        with Reader(path) as reader:
            by_topic: dict[str, list[Connection]] = {}
            for connection in reader.connections:
                by_topic.setdefault(connection.topic, []).append(connection)
            topics = []
            for name, connections in sorted(by_topic.items()):
                types = sorted({c.msgtype for c in connections})
                if len(types) > 1:
                    raise BagError(path, f"topic {name} has several types: {types}")
                topics.append(BagTopic(name, types[0], _qos(connections),
                                       sum(c.msgcount for c in connections)))
            # Sorted (stably) whatever the storage's order: the plan's times must not go back.
            messages = tuple(sorted((BagMessage(c.topic, log_ns, bytes(raw))
                                     for c, log_ns, raw in reader.messages()),
                                    key=lambda m: m.log_ns))
    except (ReaderError, OSError, ValueError, KeyError, IndexError) as error:
        raise BagError(path, f"cannot read the bag: {error}") from error
    if not messages:
        raise BagError(path, "the bag holds no messages")
    return Bag(path, tuple(topics), messages, messages[0].log_ns, messages[-1].log_ns,
               read_custom_data(path))


def _clock_cdr(bag_ns: int) -> bytes:
    sec, nanosec = divmod(bag_ns, _NS)
    clock_type = _TYPESTORE.types[CLOCK_TYPE]
    time_type = _TYPESTORE.types["builtin_interfaces/msg/Time"]
    message = clock_type(clock=time_type(sec=sec, nanosec=nanosec))
    return bytes(_TYPESTORE.serialize_cdr(message, CLOCK_TYPE))


def _check_names(bag: Bag, names: Sequence[str], option: str) -> None:
    known = {t.name for t in bag.topics}
    for name in names:
        if name not in known:
            raise ConfigError(str(bag.path), option,
                              f"a topic of the bag ({', '.join(sorted(known))})", name)


def plan_replay(bag: Bag, options: ReplayOptions) -> ReplayPlan:
    """One pass of ``bag`` as ``options`` ask; a :class:`ConfigError` names a bad option."""
    if not options.rate > 0:
        raise ConfigError(str(bag.path), "--rate", "a number > 0", options.rate)
    span = (bag.end_ns - bag.start_ns) / _NS
    if not 0 <= options.start_offset <= span:
        raise ConfigError(str(bag.path), "--start-offset",
                          f"seconds in [0, {span:.9g}] (the bag's duration)",
                          options.start_offset)
    _check_names(bag, options.topics, "--topics")
    _check_names(bag, [source for source, _ in options.remaps], "--remap")
    wanted = {t.name for t in bag.topics
              if (not options.topics or t.name in options.topics)
              and t.name not in options.exclude
              and not (options.clock and t.name == CLOCK_TOPIC)}
    remap = dict(options.remaps)
    published: dict[str, BagTopic] = {}
    for topic in bag.topics:
        if topic.name in wanted:
            name = remap.get(topic.name, topic.name)
            if name in published or (options.clock and name == CLOCK_TOPIC):
                raise ConfigError(str(bag.path), "--remap", "distinct published topic names",
                                  name)
            published[name] = BagTopic(name, topic.msgtype, topic.qos, topic.count)
    if options.clock:
        published[CLOCK_TOPIC] = BagTopic(CLOCK_TOPIC, CLOCK_TYPE, TopicQos(depth=10), 0)

    start_ns = bag.start_ns + round(options.start_offset * _NS)

    def at(log_ns: int) -> float:
        return (log_ns - start_ns) / _NS / options.rate

    scheduled: list[Scheduled] = []
    last_tick: int | None = None
    for message in bag.messages:
        if message.log_ns < start_ns or message.topic not in wanted:
            continue
        if options.clock and message.log_ns != last_tick:
            last_tick = message.log_ns
            scheduled.append(Scheduled(at(message.log_ns), CLOCK_TOPIC,
                                       _clock_cdr(message.log_ns), message.log_ns))
        scheduled.append(Scheduled(at(message.log_ns), remap.get(message.topic, message.topic),
                                   message.raw, message.log_ns))
    return ReplayPlan(tuple(published.values()), tuple(scheduled), at(bag.end_ns))


def timeline(plan: ReplayPlan, passes: int | None) -> Iterator[Scheduled]:
    """The plan's messages over ``passes`` passes (None: for ever), each pass starting where
    the previous one ended; ``at`` counts from the first pass's start."""
    for index in itertools.count() if passes is None else range(passes):
        offset = index * plan.period
        for message in plan.messages:
            yield Scheduled(message.at + offset, message.topic, message.raw, message.bag_ns)
        if not plan.messages:
            return  # an empty pass would loop for ever without yielding


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``; a :class:`ConfigError` if not installed."""
    package, _, name = msgtype.rpartition("/")
    try:
        return getattr(importlib.import_module(package.replace("/", ".")), name)
    except (ImportError, AttributeError, ValueError):
        raise ConfigError(msgtype, "type", "a message type installed here",
                          "not found") from None


# --- the shell: DDS, keys, signals ---------------------------------------------------------


class _Keys:
    """Key presses on a terminal, read without blocking (cbreak mode while in use)."""

    def __init__(self) -> None:
        self._fd = sys.stdin.fileno() if sys.stdin.isatty() else None
        self._saved: list[Any] | None = None

    def __enter__(self) -> _Keys:
        if self._fd is not None:
            self._saved = termios.tcgetattr(self._fd)
            tty.setcbreak(self._fd)
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if self._fd is not None and self._saved is not None:
            termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)

    def pressed(self) -> str:
        """The keys pressed since the last call ('' off a terminal)."""
        if self._fd is None or not select.select([self._fd], [], [], 0)[0]:
            return ""
        return os.read(self._fd, 64).decode(errors="replace")


@dataclass(frozen=True)
class ReplayResult:
    """How a replay ended: messages published, and the signal that stopped it if one did."""

    published: int
    interrupted_by: int | None


def replay_domain(domain_id: int | None) -> int:
    """The domain to replay into: ``domain_id``, else ``ROS_DOMAIN_ID``, else ROS's 0."""
    if domain_id is not None:
        return domain_id
    text = os.environ.get("ROS_DOMAIN_ID", "").strip() or "0"
    if not text.isdigit() or int(text) > MAX_DOMAIN_ID:
        raise ConfigError("environment", "ROS_DOMAIN_ID", f"an integer 0..{MAX_DOMAIN_ID}",
                          text)
    return int(text)


def play(plan: ReplayPlan, loop: bool, domain_id: int) -> ReplayResult:
    """Publish ``plan`` (for ever if ``loop``) in ``domain_id``, confined to loopback; space
    pauses and resumes on a terminal; SIGINT or SIGTERM stops between two messages."""
    # Here, not at the top: the planner and its tests need no rclpy.
    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    # Here too: the runner imports the recorder, which imports this module.
    from fwds_bringup.recorder import StopRequest
    from fwds_bringup.run import stop_on_signals

    check_confined({**os.environ, "ROS_DOMAIN_ID": str(domain_id)})
    classes = {t.name: message_class(t.msgtype) for t in plan.topics}
    stop = StopRequest()
    context = Context()
    published = 0
    with stop_on_signals(stop):
        rclpy.init(context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = rclpy.create_node("fwds_replay", context=context)
            publishers = {}
            for topic in plan.topics:
                qos = QoSProfile(  # type: ignore[no-untyped-call]  # rclpy leaves it untyped
                    history=HistoryPolicy.KEEP_LAST, depth=topic.qos.depth,
                    reliability=(ReliabilityPolicy.RELIABLE if topic.qos.reliable
                                 else ReliabilityPolicy.BEST_EFFORT),
                    durability=(DurabilityPolicy.TRANSIENT_LOCAL if topic.qos.transient_local
                                else DurabilityPolicy.VOLATILE))
                publishers[topic.name] = node.create_publisher(classes[topic.name], topic.name,
                                                               qos)
            _await_subscribers(node, publishers, stop)
            with _Keys() as keys:
                origin = time.monotonic()
                paused_at: float | None = None
                for message in timeline(plan, None if loop else 1):
                    while stop.signal is None:
                        if " " in keys.pressed():
                            if paused_at is None:
                                paused_at = time.monotonic()
                                print("fwds replay: paused (space resumes)", file=sys.stderr)
                            else:
                                origin += time.monotonic() - paused_at
                                paused_at = None
                                print("fwds replay: resumed", file=sys.stderr)
                        wait = origin + message.at - time.monotonic()
                        if paused_at is None and wait <= 0:
                            break
                        time.sleep(SLICE if paused_at is not None else min(wait, SLICE))
                    if stop.signal is not None:
                        break
                    publishers[message.topic].publish(message.raw)
                    published += 1
            # A writer destroyed with unacknowledged samples drops them: the last messages would
            # never arrive.
            acked_by = time.monotonic() + ACK_TIMEOUT
            for publisher in publishers.values():
                left = max(acked_by - time.monotonic(), 0.0)
                publisher.wait_for_all_acked(Duration(nanoseconds=round(left * _NS)))
            node.destroy_node()  # type: ignore[no-untyped-call]
        finally:
            context.try_shutdown()
    return ReplayResult(published, stop.signal)


def _await_subscribers(node: Any, publishers: dict[str, Any], stop: StopRequest) -> None:
    """Until every publisher has matched the subscribers the graph shows on its topic, and
    the graph shows one at least, then :data:`MATCH_SETTLE` more, or :data:`MATCH_TIMEOUT`
    (s): a reader drops what a writer it has not matched yet sends, so a waiting recorder
    would miss the first messages."""
    end = time.monotonic() + MATCH_TIMEOUT
    while stop.signal is None and time.monotonic() < end:
        present = {name: node.count_subscribers(name) for name in publishers}
        if any(present.values()) and all(
                publisher.get_subscription_count() >= present[name]
                for name, publisher in publishers.items()):
            time.sleep(MATCH_SETTLE)
            return
        time.sleep(SLICE)
