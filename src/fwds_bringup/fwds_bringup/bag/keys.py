"""The ``custom_data`` keys of a bag this project writes (rosbag2 metadata), and the reading of
the one that is not plain text, in a module of their own so that reading them imports nothing
heavy."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import yaml

from fwds_bringup.bag.errors import BagError

SCENARIO_KEY = "fwds.scenario"
"""``custom_data`` key of the scenario's YAML text."""
SCENARIO_NAME_KEY = "fwds.scenario_name"
"""``custom_data`` key of the scenario's name."""
NETWORK_KEY = "fwds.network"
"""``custom_data`` key of a host run's network (YAML: hosts, discovery, packet faults)."""
PUBLISHERS_KEY = "fwds.publishers"
"""``custom_data`` key of every publisher the run's recorder saw on a topic of the run (YAML:
a list of :meth:`fwds_sim.wire.origin.PublisherNote.record`)."""


def publisher_notes(bag: Path, custom_data: Mapping[str, object]
                    ) -> tuple[dict[str, str | bool], ...]:
    """The recorder's notes of the run's publishers in a bag's ``custom_data`` (() if it has
    none); a :class:`BagError` if they are not a YAML list of mappings."""
    text = custom_data.get(PUBLISHERS_KEY)
    if text is None:
        return ()
    try:
        notes = yaml.safe_load(str(text))
    except yaml.YAMLError as exc:
        raise BagError(bag, f"metadata.yaml custom_data {PUBLISHERS_KEY} is not YAML: "
                       f"{exc}") from exc
    if not isinstance(notes, list) or not all(isinstance(n, dict) for n in notes):
        raise BagError(bag, f"metadata.yaml custom_data {PUBLISHERS_KEY}: a list of "
                       "publishers expected")
    return tuple(notes)
