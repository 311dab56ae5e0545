"""The replay schedule, pure and rclpy-free: which messages of a bag go out, on which
(remapped) topic, with which QoS, and when, after the topic filters, the start offset and
the rate (``fwds replay``; the player is :mod:`fwds_bringup.dds.player`).

Times: a message goes out ``(log_time - start) / rate`` seconds of wall time after the
replay's start, where ``start`` is the bag's first log time plus the start offset (bag
seconds). With ``--clock`` a ``/clock`` tick at each distinct log time precedes the messages
logged then (the bag's own ``/clock`` is left out), so nodes on ``use_sim_time`` follow it.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

from fwds_bringup.bag.format import ROSBAGS_KIT, serialize
from fwds_bringup.bag.reader import Bag, BagTopic
from fwds_kinematics.errors import ConfigError
from fwds_sim.wire.clock import clock_message
from fwds_sim.wire.contract import CLOCK_TOPIC, CLOCK_TYPE
from fwds_sim.wire.qos import QOS, QosKind
from fwds_sim.wire.time import NS_PER_S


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


def _clock_cdr(bag_ns: int) -> bytes:
    return serialize(clock_message(ROSBAGS_KIT, bag_ns))


def _check_names(bag: Bag, names: Sequence[str], option: str) -> None:
    known = {t.name for t in bag.topics}
    for name in names:
        if name not in known:
            raise ConfigError(str(bag.path), option,
                              f"a topic of the bag ({', '.join(sorted(known))})", name)


def chosen_topics(bag: Bag, topics: Sequence[str], exclude: Sequence[str]
                  ) -> tuple[BagTopic, ...]:
    """The bag's topics named in ``topics`` (all of them when it is empty) but not in
    ``exclude``; a name the bag lacks is refused naming its option."""
    _check_names(bag, topics, "--topics")
    _check_names(bag, exclude, "--exclude")
    return tuple(t for t in bag.topics
                 if (not topics or t.name in topics) and t.name not in exclude)


def plan_replay(bag: Bag, options: ReplayOptions) -> ReplayPlan:
    """One pass of ``bag`` as ``options`` ask; a :class:`ConfigError` names a bad option."""
    if not options.rate > 0:
        raise ConfigError(str(bag.path), "--rate", "a number > 0", options.rate)
    span = (bag.end_ns - bag.start_ns) / NS_PER_S
    if not 0 <= options.start_offset <= span:
        raise ConfigError(str(bag.path), "--start-offset",
                          f"seconds in [0, {span:.9g}] (the bag's duration)",
                          options.start_offset)
    _check_names(bag, [source for source, _ in options.remaps], "--remap")
    wanted = {t.name for t in chosen_topics(bag, options.topics, options.exclude)
              if not (options.clock and t.name == CLOCK_TOPIC)}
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
        published[CLOCK_TOPIC] = BagTopic(CLOCK_TOPIC, CLOCK_TYPE, QOS[QosKind.CLOCK], 0)

    start_ns = bag.start_ns + round(options.start_offset * NS_PER_S)

    def at(log_ns: int) -> float:
        return (log_ns - start_ns) / NS_PER_S / options.rate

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
