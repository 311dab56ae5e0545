"""``fwds info BAG``: what a bag holds, like ``ros2 bag info``.

A rosbag2 directory (``metadata.yaml`` + storage files, as this project writes) is summarised
from its ``metadata.yaml``, as ``ros2 bag info`` does (PyYAML's C loader: rosbags' reader
would parse it, and each topic's QoS, with a pure-Python YAML parser, most of this verb's
time), after the mcap library has found each MCAP file's summary (a file without one was cut
short); a bare ``.mcap`` file (from any ROS 2 tool) with the mcap library's summary, so a file
without its metadata.yaml can still be inspected. A bag cut short (an MCAP file without its
footer and summary, its writer killed; often no metadata.yaml either) is read record by record
up to where it ends (:func:`fwds_bringup.bag.mcap_scan.scan_mcap`): what is there is listed, and the
summary says where it is truncated.
"""

from __future__ import annotations

import struct
from collections import Counter
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.summary import Summary

from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.keys import publisher_notes
from fwds_bringup.bag.mcap_scan import McapTopic, Truncation, mcap_files, scan_mcap
from fwds_bringup.bag.metadata import METADATA_FILE, read_metadata
from fwds_sim.wire.time import NS_PER_S


@dataclass(frozen=True)
class TopicInfo:
    """One topic: name, message type, message count, serialization format."""

    name: str
    msgtype: str
    count: int
    serialization: str


@dataclass(frozen=True)
class BagInfo:
    """A bag's summary; times in integer nanoseconds."""

    path: Path
    files: tuple[str, ...]
    size_bytes: int
    storage: str
    start_ns: int
    end_ns: int
    messages: int
    topics: tuple[TopicInfo, ...]
    truncation: Truncation | None = None
    """Where the bag was cut short; None for a whole bag."""
    publishers: tuple[dict[str, str | bool], ...] = ()
    """The publishers the run's recorder saw (:data:`PUBLISHERS_KEY`); none for other bags."""

    def text(self) -> str:
        """The summary as ``ros2 bag info`` lays it out."""
        width = max((len(t.name) for t in self.topics), default=0)
        type_width = max((len(t.msgtype) for t in self.topics), default=0)
        lines = [
            f"Files:             {', '.join(self.files)}",
            f"Bag size:          {self.size_bytes / 2**20:.1f} MiB",
            f"Storage id:        {self.storage}",
            f"Duration:          {(self.end_ns - self.start_ns) / NS_PER_S:.9f} s",
            f"Start:             {_when(self.start_ns)}",
            f"End:               {_when(self.end_ns)}",
            f"Messages:          {self.messages}",
        ]
        if self.truncation is not None:
            lines.append(f"Truncated:         {self.truncation.text()}")
        lines.append("Topic information:")
        lines += [f"  {t.name:<{width}}  {t.msgtype:<{type_width}}  {t.count:>8}  {t.serialization}"
                  for t in self.topics]
        if self.publishers:
            others = [p for p in self.publishers if not p.get("expected")]
            lines.append(f"Publishers:        {len(self.publishers)} seen, {len(others)} not "
                         "started by the run")
            lines += [f"  {p.get('topic')}  {p.get('node')}  gid {p.get('gid')}  "
                      f"{p.get('first_seen')} .. {p.get('last_seen')}" for p in others]
        return "\n".join(lines)


def _when(ns: int) -> str:
    stamp = datetime.fromtimestamp(ns / NS_PER_S, tz=UTC).strftime("%Y-%m-%d %H:%M:%S")
    return f"{stamp}.{ns % 10**9:09d} UTC ({ns / NS_PER_S:.9f})"


def bag_info(path: Path) -> BagInfo:
    """Summarise the bag at ``path``; a missing, damaged or unreadable bag is a
    :class:`BagError`, as it is for every verb that reads a bag."""
    if path.is_file() and path.suffix == ".mcap":
        return _mcap_info(path)
    if not path.is_dir():
        raise BagError(path, "no such bag" if not path.exists()
                       else "expected a rosbag2 directory or an .mcap file")
    metadata = read_metadata(path)
    if metadata is None:
        files = mcap_files(path, None)
        if files:  # a recording whose writer was killed before it wrote metadata.yaml
            return _scanned_info(path, files)
        raise BagError(path, "no metadata.yaml: not a rosbag2 bag, or its writer was killed "
                             "before closing it")
    information = dict(metadata.information)
    files = mcap_files(path, metadata)
    try:
        names, size = _files(path)
    except OSError as error:
        raise BagError(path, f"cannot read the bag: {error}") from error
    missing = [name for name in metadata.relative_file_paths if Path(name).name not in names]
    if missing:
        raise BagError(path, f"cannot read the bag: storage files missing: {missing}")
    if not all(_summary(file) for file in files):
        return _scanned_info(path, files)  # an MCAP file without its footer: cut short
    try:
        return _metadata_info(path, information, names, size)
    except (KeyError, TypeError, ValueError) as error:
        raise BagError(path, f"cannot read the bag's metadata: {error}") from error


def _metadata_info(path: Path, information: dict[str, Any], names: tuple[str, ...],
                   size: int) -> BagInfo:
    """A whole bag's summary from its ``rosbag2_bagfile_information``."""
    topics = tuple(sorted(
        (TopicInfo(str(entry["topic_metadata"]["name"]), str(entry["topic_metadata"]["type"]),
                   int(entry["message_count"]),
                   str(entry["topic_metadata"].get("serialization_format", "cdr")))
         for entry in information["topics_with_message_count"]), key=lambda t: t.name))
    start = int(information["starting_time"]["nanoseconds_since_epoch"])
    end = start + int(information["duration"]["nanoseconds"])
    custom = information.get("custom_data") or {}
    return BagInfo(path, names, size, str(information["storage_identifier"]), start, end,
                   int(information["message_count"]), topics,
                   publishers=publisher_notes(path, custom))


def _summary(file: Path) -> Summary | None:
    """An MCAP file's summary section; None if it has none or a damaged one (cut short)."""
    try:
        with file.open("rb") as stream:
            return make_reader(stream).get_summary()
    except (McapError, OSError, ValueError, struct.error):
        return None


def _files(bag_dir: Path) -> tuple[tuple[str, ...], int]:
    """The storage files of a bag directory (all but metadata.yaml) and their total size."""
    names = tuple(sorted(p.name for p in bag_dir.iterdir() if p.name != METADATA_FILE))
    return names, sum((bag_dir / name).stat().st_size for name in names)


def _mcap_info(path: Path) -> BagInfo:
    summary = _summary(path)  # None: no footer, or a damaged one: read it record by record
    if summary is None or summary.statistics is None:
        return _scanned_info(path, [path])
    stats = summary.statistics
    topics = tuple(sorted(
        (TopicInfo(channel.topic, summary.schemas[channel.schema_id].name,
                   stats.channel_message_counts.get(channel_id, 0), channel.message_encoding)
         for channel_id, channel in summary.channels.items()),
        key=lambda t: t.name))
    return BagInfo(path, (path.name,), path.stat().st_size, "mcap", stats.message_start_time,
                   stats.message_end_time, stats.message_count, topics)


def _scanned_info(path: Path, files: list[Path]) -> BagInfo:
    """The summary of MCAP ``files`` read record by record, up to where one was cut short."""
    counts: Counter[McapTopic] = Counter()
    first: int | None = None
    last = 0

    def count(topic: McapTopic, log_ns: int, _: bytes) -> None:
        nonlocal first, last
        counts[topic] += 1
        first = log_ns if first is None else min(first, log_ns)
        last = max(last, log_ns)

    truncation = None
    declared: set[McapTopic] = set()
    for file in files:
        scan = scan_mcap(file, count)  # a BagError naming the file (in the bag) if damaged
        declared.update(scan.channels.values())
        truncation = scan.truncation or truncation
    topics = tuple(sorted((TopicInfo(t.topic, t.msgtype, counts[t], t.encoding)
                           for t in declared), key=lambda t: t.name))
    names, size = _files(path) if path.is_dir() else ((path.name,), path.stat().st_size)
    return BagInfo(path, names, size, "mcap", first or 0, last, sum(counts.values()), topics,
                   truncation)
