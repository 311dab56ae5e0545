"""A bag's raw messages streamed past a reader, whatever shape the bag is in.

A whole rosbag2 directory is read with rosbags, only the wanted topics; one that rosbags cannot
open (an MCAP file without its footer: its writer was killed), a directory without
``metadata.yaml``, or a bare ``.mcap`` file is read linearly with the mcap library up to its
last complete record (:func:`~fwds_bringup.bag.mcap_scan.scan_mcap`), and where it ends is
told. The bag's metadata comes with it: the directory's, else the one a whole MCAP file
carries at its end.
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.mcap_scan import McapTopic, Truncation, mcap_files, scan_mcap
from fwds_bringup.bag.metadata import MCAP_RECORD, BagMetadata, parse_metadata, read_metadata

Wants = Callable[[str, str], bool]
"""Whether the reader takes a topic (name, ``pkg/msg/Type``); told of every topic once."""
Take = Callable[[str, str, int, bytes], None]
"""One message of a wanted topic: topic, type, log time (ns), CDR bytes."""


@dataclass(frozen=True)
class Streamed:
    """What a streamed bag told besides its messages."""

    metadata: BagMetadata | None
    """The directory's metadata, else an MCAP file's own record, else None."""
    truncation: Truncation | None
    """Where a file read linearly ends before its footer (None: it is whole)."""
    directory_metadata: bool
    """Whether :attr:`metadata` is the directory's metadata.yaml."""


def stream_bag(path: Path, wants: Wants, take: Take) -> Streamed:
    """Stream the bag at ``path`` (a rosbag2 directory or a bare ``.mcap`` file) into
    ``take``. Raises :class:`BagError` if it is missing, not a bag, or damaged before any
    record."""
    if path.is_file() and path.suffix == ".mcap":
        return _linearly([path], wants, take, None)
    if not path.is_dir():
        raise BagError(path, "not a rosbag2 directory nor an .mcap file" if path.exists()
                       else "no such bag (a rosbag2 directory or an .mcap file)")
    metadata = read_metadata(path)
    files = mcap_files(path, metadata)
    if metadata is None and not files:
        raise BagError(path, "no metadata.yaml and no .mcap file: not a rosbag2 bag")
    unreadable = "no metadata.yaml" if metadata is None else _rosbag2(path, wants, take)
    if unreadable is None:
        return Streamed(metadata, None, True)
    if not files:
        raise BagError(path, f"cannot open the bag: {unreadable}")
    return _linearly(files, wants, take, metadata)


def _linearly(files: list[Path], wants: Wants, take: Take,
              metadata: BagMetadata | None) -> Streamed:
    """Each MCAP file record by record; the metadata given, else the last whole file's."""
    truncation: Truncation | None = None
    embedded: BagMetadata | None = None

    def each(channel: McapTopic, log_ns: int, raw: bytes) -> None:
        if wants(channel.topic, channel.msgtype):
            take(channel.topic, channel.msgtype, log_ns, raw)

    for file in files:
        scan = scan_mcap(file, each)
        for channel in scan.channels.values():
            wants(channel.topic, channel.msgtype)
        truncation = scan.truncation or truncation
        text = scan.metadata.get(MCAP_RECORD, {}).get("serialized_metadata")
        if text is not None:
            with contextlib.suppress(BagError):  # a copy that does not parse: read without
                embedded = parse_metadata(text, file)
    directory = metadata is not None
    return Streamed(metadata if directory else embedded, truncation, directory)


def _rosbag2(bag_dir: Path, wants: Wants, take: Take) -> str | None:
    """A whole rosbag2 directory with rosbags; why its storage cannot be opened (nothing is
    read then), or None."""
    try:
        reader = Reader(bag_dir)
        reader.open()
    except (ReaderError, OSError) as exc:
        return str(exc)
    try:
        wanted = [c for c in reader.connections if wants(c.topic, c.msgtype)]
        if not wanted:
            return None  # (no connections would mean every message to reader.messages)
        try:
            for connection, timestamp, raw in reader.messages(connections=wanted):
                take(connection.topic, connection.msgtype, timestamp, raw)
        except (ReaderError, ValueError, IndexError, struct.error) as exc:
            raise BagError(bag_dir, f"damaged bag: {exc!r}") from exc
    finally:
        reader.close()
    return None
