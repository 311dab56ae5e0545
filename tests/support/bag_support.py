"""Damaged and incomplete bags made from whole ones (imported as ``tests.support.bag_support``).

A recording cut short is made as a crash leaves it: the MCAP file's first bytes only (no
footer, no summary) and, unless asked, no metadata.yaml (rosbag2 writers write it on closing).
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.bag.keys import PUBLISHERS_KEY


@dataclass(frozen=True, order=True)
class Chunk:
    """One chunk of a whole MCAP file: its byte range and the log times (ns) it holds."""

    start: int
    end: int
    first_ns: int
    last_ns: int


def mcap_file(bag: Path) -> Path:
    """The one MCAP file of a rosbag2 directory."""
    (file,) = bag.glob("*.mcap")
    return file


def chunks(file: Path) -> list[Chunk]:
    """The chunks of a whole MCAP file, from its summary, in file order."""
    with file.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    return sorted(Chunk(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length,
                        c.message_start_time, c.message_end_time)
                  for c in summary.chunk_indexes)


def cut_bag(bag: Path, dest: Path, keep_bytes: int, *, keep_metadata: bool = False) -> Path:
    """A copy of rosbag2 directory ``bag`` at ``dest`` whose MCAP file keeps only its first
    ``keep_bytes`` bytes; returns ``dest``."""
    dest.mkdir(parents=True)
    source = mcap_file(bag)
    (dest / source.name).write_bytes(source.read_bytes()[:keep_bytes])
    if keep_metadata:
        shutil.copy(bag / "metadata.yaml", dest / "metadata.yaml")
    return dest


def copy_without(bag: Path, dest: Path, topics: Collection[str],
                 dropped: Collection[tuple[str, int]] = ()) -> Path:
    """A whole copy of rosbag2 directory ``bag`` at ``dest`` without ``topics``, nor the
    ``dropped`` messages (a topic and a message's index in it), the custom data kept;
    returns ``dest``."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader, Writer(dest, version=9,
                                        storage_plugin=StoragePlugin.MCAP) as writer:
        metadata = yaml.safe_load((bag / "metadata.yaml").read_text(encoding="utf-8"))
        for key, value in metadata["rosbag2_bagfile_information"]["custom_data"].items():
            writer.set_custom_data(key, value)
        kept = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=typestore)
                for c in reader.connections if c.topic not in topics}
        seen: dict[str, int] = {}
        for connection, timestamp, raw in reader.messages():
            index = seen[connection.topic] = seen.get(connection.topic, -1) + 1
            if connection.id in kept and (connection.topic, index) not in dropped:
                writer.write(kept[connection.id], timestamp, raw)
    return dest


_RECORD_AND_DIE = """
import os, signal, sys
from pathlib import Path
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
source, dest, die_after_ns = Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])
typestore = get_typestore(Stores.ROS2_JAZZY)
with Reader(source) as reader:
    writer = Writer(dest, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    out = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=typestore)
           for c in reader.connections}
    for connection, timestamp, raw in reader.messages():
        if timestamp > die_after_ns:
            os.kill(os.getpid(), signal.SIGKILL)
        writer.write(out[connection.id], timestamp, raw)
"""


def killed_recording(bag: Path, dest: Path, die_after_ns: int) -> Path:
    """Record ``bag``'s messages again into ``dest`` with rosbags' writer (as the recorder
    does) in a process SIGKILLed at the first message logged after ``die_after_ns``: what a
    crash leaves (closed chunks only, no footer, no metadata.yaml); returns ``dest``."""
    done = subprocess.run([sys.executable, "-c", _RECORD_AND_DIE, str(bag), str(dest),
                           str(die_after_ns)], check=False, timeout=60)
    assert done.returncode == -signal.SIGKILL
    return dest


def with_publishers(bag: Path, dest: Path, notes: list[dict[str, object]]) -> Path:
    """A copy of ``bag`` whose metadata carries the recorder's publisher ``notes``."""
    shutil.copytree(bag, dest)
    meta = dest / "metadata.yaml"
    document = yaml.safe_load(meta.read_text())
    document["rosbag2_bagfile_information"]["custom_data"][PUBLISHERS_KEY] = yaml.safe_dump(notes)
    meta.write_text(yaml.safe_dump(document))
    return dest

