"""A bag's rosbag2 metadata, read one way: the ``rosbag2_bagfile_information`` of a
directory's ``metadata.yaml``, or of the ``rosbag2`` metadata record that rosbag2 (and the
batch writer) puts at the end of each MCAP file, with libyaml's loader where PyYAML has it (it
does in its wheels: ten times rosbags' own YAML reader).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from fwds_bringup.bag.errors import BagError

METADATA_FILE = "metadata.yaml"
"""A rosbag2 directory's metadata, beside its storage files."""

MCAP_RECORD = "rosbag2"
"""The MCAP metadata record holding the text of metadata.yaml (its ``serialized_metadata``)."""

_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class BagMetadata:
    """The ``rosbag2_bagfile_information`` of a bag, as its writer wrote it."""

    information: Mapping[str, Any]

    @property
    def custom_data(self) -> dict[str, str]:
        """``custom_data`` as strings (empty if there is none)."""
        custom = self.information.get("custom_data") or {}
        return ({str(key): str(value) for key, value in custom.items()}
                if isinstance(custom, dict) else {})

    @property
    def relative_file_paths(self) -> list[str]:
        """The storage files it lists, in order (names relative to the bag directory)."""
        return [str(name) for name in self.information.get("relative_file_paths") or []]


def parse_metadata(text: str, where: Path) -> BagMetadata:
    """The metadata of ``text`` (a metadata.yaml, with or without its root key); a
    :class:`BagError` naming ``where`` if it is not one."""
    try:
        document = yaml.load(text, Loader=_LOADER)
    except yaml.YAMLError as error:
        raise BagError(where, f"cannot read the bag's metadata: {error}") from error
    if isinstance(document, dict):
        inner = document.get("rosbag2_bagfile_information", document)
        if isinstance(inner, dict):
            return BagMetadata(inner)
    raise BagError(where, "cannot read the bag's metadata: no rosbag2_bagfile_information")


def read_metadata(path: Path) -> BagMetadata | None:
    """The metadata of the bag at ``path`` (a rosbag2 directory, or a bare ``.mcap`` file);
    None if it has none (a directory without metadata.yaml: its writer was killed; an MCAP
    file without the record). A :class:`BagError` if it is there but cannot be read."""
    try:
        if path.is_dir():
            file = path / METADATA_FILE
            return (parse_metadata(file.read_text(encoding="utf-8"), path)
                    if file.is_file() else None)
        with path.open("rb") as stream:
            records = [m.metadata.get("serialized_metadata", "")
                       for m in make_reader(stream).iter_metadata() if m.name == MCAP_RECORD]
    except (OSError, ValueError, McapError) as error:  # unreadable, not UTF-8, no footer
        raise BagError(path, f"cannot read the bag's metadata: {error}") from error
    return parse_metadata(records[0], path) if records else None
