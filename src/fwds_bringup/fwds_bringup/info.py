"""``fwds info BAG``: what a bag holds, like ``ros2 bag info``.

A rosbag2 directory (``metadata.yaml`` + storage files, as this project writes) is read with
rosbags; a bare ``.mcap`` file (from any ROS 2 tool) with the mcap library's summary, so a file
without its metadata.yaml can still be inspected.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader, ReaderError

from fwds_kinematics.errors import ConfigError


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

    def text(self) -> str:
        """The summary as ``ros2 bag info`` lays it out."""
        width = max((len(t.name) for t in self.topics), default=0)
        type_width = max((len(t.msgtype) for t in self.topics), default=0)
        lines = [
            f"Files:             {', '.join(self.files)}",
            f"Bag size:          {self.size_bytes / 2**20:.1f} MiB",
            f"Storage id:        {self.storage}",
            f"Duration:          {(self.end_ns - self.start_ns) / 1e9:.9f} s",
            f"Start:             {_when(self.start_ns)}",
            f"End:               {_when(self.end_ns)}",
            f"Messages:          {self.messages}",
            "Topic information:",
        ]
        lines += [f"  {t.name:<{width}}  {t.msgtype:<{type_width}}  {t.count:>8}  {t.serialization}"
                  for t in self.topics]
        return "\n".join(lines)


def _when(ns: int) -> str:
    stamp = datetime.fromtimestamp(ns / 1e9, tz=UTC).strftime("%Y-%m-%d %H:%M:%S")
    return f"{stamp}.{ns % 10**9:09d} UTC ({ns / 1e9:.9f})"


def bag_info(path: Path) -> BagInfo:
    """Summarise the bag at ``path``; a missing or unreadable bag is a :class:`ConfigError`."""
    if path.is_file() and path.suffix == ".mcap":
        return _mcap_info(path)
    if not (path / "metadata.yaml").is_file():
        raise ConfigError(str(path), "BAG", "a rosbag2 directory (with metadata.yaml) or an "
                          ".mcap file", "no such bag" if not path.exists() else "no metadata.yaml")
    try:
        with Reader(path) as reader:
            topics = tuple(
                TopicInfo(c.topic, c.msgtype, c.msgcount,
                          getattr(c.ext, "serialization_format", "cdr"))
                for c in sorted(reader.connections, key=lambda c: c.topic))
            files = tuple(sorted(p.name for p in path.iterdir() if p.name != "metadata.yaml"))
            size = sum((path / name).stat().st_size for name in files)
            # rosbags' end time is exclusive: one nanosecond past the last message.
            end = reader.end_time - 1 if reader.message_count else reader.start_time
            metadata = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))
            storage = str(metadata["rosbag2_bagfile_information"]["storage_identifier"])
            return BagInfo(path, files, size, storage, reader.start_time, end,
                           reader.message_count, topics)
    except (ReaderError, KeyError, TypeError, yaml.YAMLError) as error:
        raise ConfigError(str(path), "BAG", "a readable rosbag2 bag", str(error)) from error


def _mcap_info(path: Path) -> BagInfo:
    try:
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
    except (McapError, OSError, ValueError) as error:
        raise ConfigError(str(path), "BAG", "a readable MCAP file", str(error)) from error
    if summary is None or summary.statistics is None:
        raise ConfigError(str(path), "BAG", "an MCAP file with a summary section",
                          "no summary (cut short?)")
    stats = summary.statistics
    topics = tuple(sorted(
        (TopicInfo(channel.topic, summary.schemas[channel.schema_id].name,
                   stats.channel_message_counts.get(channel_id, 0), channel.message_encoding)
         for channel_id, channel in summary.channels.items()),
        key=lambda t: t.name))
    return BagInfo(path, (path.name,), path.stat().st_size, "mcap", stats.message_start_time,
                   stats.message_end_time, stats.message_count, topics)
