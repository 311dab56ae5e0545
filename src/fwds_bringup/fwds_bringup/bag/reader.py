"""A whole bag in memory, without rclpy: its topics (type, offered QoS), its messages' raw CDR
bytes and log times, and its ``custom_data``; a rosbag2 directory or a bare ``.mcap`` file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    QosDurability,
    QosHistory,
    QosReliability,
)
from rosbags.rosbag2 import Reader, ReaderError

from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.metadata import METADATA_FILE, read_metadata
from fwds_sim.wire.qos import QOS, QosKind, QosSpec


@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag: name, ``pkg/msg/Type``, the QoS to offer, message count."""

    name: str
    msgtype: str
    qos: QosSpec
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
    """The metadata's ``custom_data`` (the scenario of a bag of ``fwds``, see bag.format)."""


def _qos(connections: Sequence[Connection]) -> QosSpec:
    """The QoS to offer for a topic recorded from ``connections``' publishers.

    The strongest any of them offered: a reliable, transient-local writer also matches
    best-effort and volatile readers, so no subscriber of the original run is left out.
    """
    profiles = [p for c in connections if isinstance(c.ext, ConnectionExtRosbag2)
                for p in c.ext.offered_qos_profiles]
    if not profiles:
        return QOS[QosKind.DATA]
    depths = [p.depth for p in profiles if p.history is QosHistory.KEEP_LAST and p.depth > 0]
    return QosSpec(
        depth=max(depths, default=QOS[QosKind.DATA].depth),
        reliable=any(p.reliability is not QosReliability.BEST_EFFORT for p in profiles),
        transient_local=any(p.durability is QosDurability.TRANSIENT_LOCAL for p in profiles),
        keep_all=any(p.history is QosHistory.KEEP_ALL for p in profiles))


def read_custom_data(path: Path) -> dict[str, str]:
    """The ``custom_data`` of the bag at ``path`` (:func:`~fwds_bringup.bag.metadata.
    read_metadata`); empty if it has no metadata. Raises :class:`BagError` if it cannot be
    read."""
    metadata = read_metadata(path)
    return {} if metadata is None else metadata.custom_data


def read_bag(path: Path) -> Bag:
    """Read the rosbag2 directory or bare ``.mcap`` file at ``path`` into memory, with its
    ``custom_data``.

    Raises :class:`BagError` if it is missing, damaged or holds a topic under two types.
    """
    if not path.exists():
        raise BagError(path, "no such bag")
    if path.is_dir() and not (path / METADATA_FILE).is_file():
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
