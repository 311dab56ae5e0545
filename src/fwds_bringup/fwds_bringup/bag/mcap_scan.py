"""Linear scanning of MCAP files, for bags whose writer did not close them (no footer, often
no ``metadata.yaml``): every message up to the last complete record, and where it stops.
"""

from __future__ import annotations

import re
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.metadata import BagMetadata

_READ_ERRORS = (McapError, struct.error, ValueError, KeyError, IndexError)
"""What the mcap library raises on a file that ends or turns to garbage inside a record."""


@dataclass(frozen=True)
class Truncation:
    """Where an MCAP file cut short (no footer: its writer did not close it) stops being
    readable: after ``readable_bytes`` of its ``size_bytes``, for the reason ``problem``."""

    file: Path
    readable_bytes: int
    size_bytes: int
    problem: str

    def text(self) -> str:
        """One line: the file, where it stops being readable, and why."""
        return (f"{self.file.name} is truncated: readable up to byte {self.readable_bytes:,} "
                f"of {self.size_bytes:,} ({self.problem})")


@dataclass(frozen=True)
class McapTopic:
    """A channel of an MCAP file: its topic, message type (its schema's name) and encoding."""

    topic: str
    msgtype: str
    encoding: str


@dataclass(frozen=True)
class McapScan:
    """What one linear pass over an MCAP file found: its channels by id, its metadata records
    by name (a rosbag2 writer puts its metadata there on closing), and where it was cut short
    (None if the file is whole, footer included)."""

    channels: dict[int, McapTopic]
    metadata: dict[str, dict[str, str]]
    truncation: Truncation | None


def scan_mcap(file: Path, on_message: Callable[[McapTopic, int, bytes], None]) -> McapScan:
    """Read ``file`` from the start, calling ``on_message(topic, log_ns, data)`` for each
    message in file order, and stop at the end or at the first record that is cut short or
    damaged (reported in :attr:`McapScan.truncation`).

    Raises :class:`BagError` if the file cannot be opened, or is damaged before the end of its
    header record (not an MCAP file, or cut inside the header).
    """
    try:
        size = file.stat().st_size
        stream = file.open("rb")
    except OSError as exc:
        raise BagError(file, f"cannot read the file: {exc.strerror}") from exc
    schemas: dict[int, str] = {}
    channels: dict[int, McapTopic] = {}
    metadata: dict[str, dict[str, str]] = {}
    readable, header_seen = 0, False
    with stream:
        # No record of the file can be larger than the file: a garbage length is refused.
        records = StreamReader(stream, record_size_limit=size).records
        try:
            for record in records:
                if isinstance(record, Header):
                    header_seen = True
                elif isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = McapTopic(
                        record.topic, schemas.get(record.schema_id, ""), record.message_encoding)
                elif isinstance(record, Message):
                    if record.channel_id not in channels:
                        msg = f"a message on channel {record.channel_id}, never declared"
                        raise McapError(msg)
                    on_message(channels[record.channel_id], record.log_time, record.data)
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                # A chunk's records come out once the whole chunk has been read.
                readable = stream.tell()
        except _READ_ERRORS as exc:
            if not header_seen:
                raise BagError(file, f"damaged: not an MCAP file, or cut inside its header "
                                     f"({exc!r})") from exc
            problem = ("ends inside a record: cut short, no footer" if stream.tell() >= size
                       else f"damaged record: {exc!r}")
            return McapScan(channels, metadata, Truncation(file, readable, size, problem))
    return McapScan(channels, metadata, None)


def _natural(name: str) -> list[int | str]:
    """Sort key putting ``bag_2.mcap`` before ``bag_10.mcap`` (rosbag2's split files)."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


def mcap_files(bag_dir: Path, metadata: BagMetadata | None) -> list[Path]:
    """The bag's MCAP files, in order: metadata.yaml's list, else every ``*.mcap`` there."""
    if metadata is not None:
        names = [Path(name).name for name in metadata.relative_file_paths]
        return [bag_dir / name for name in names if name.endswith(".mcap")]
    return sorted(bag_dir.glob("*.mcap"), key=lambda p: _natural(p.name))
