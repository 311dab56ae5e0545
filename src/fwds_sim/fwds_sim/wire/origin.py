"""Who may publish what, as plain data (docs/security.md): the publishers a node trusts per
topic, a conflict (a publisher nobody trusts, seen on a guarded topic), what a follower does
while one is present, and the recorder's notes of every publisher of a run.

Nodes take a guarded topic's messages with the publisher's GID (:mod:`fwds_sim.ros.origin`)
and refuse those of any other publisher; the conflicts go into their statuses under
:data:`CONFLICT_KEY`.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

CONFLICT_KEY = "publisher_conflict"
"""KeyValue key of a status while a guarded input has a publisher nobody trusts (absent
otherwise, so a clean run's statuses have exactly the contract's keys)."""
_SEPARATOR = "; "


class ConflictPolicy(enum.Enum):
    """What a follower does while its leader posture has a second publisher."""

    HOLD = "hold"
    """Slow to a stop, as on a stale leader, until it is gone (mode "leader conflict")."""
    IGNORE = "ignore"
    """Keep following the identified leader (the other's postures are refused either way)."""


DEFAULT_CONFLICT_POLICY = ConflictPolicy.HOLD


@dataclass(frozen=True)
class Conflict:
    """A publisher on a guarded ``topic`` that the node does not trust: its node (fully
    qualified; ``?`` while the graph does not name it), its endpoint GID (hex) and since when
    (UTC, ISO 8601) the node has seen it."""

    topic: str
    node: str
    gid: str
    since: str

    def text(self) -> str:
        """One conflict as its status value says it."""
        return f"{self.topic} from {self.node} gid {self.gid} since {self.since}"

    @staticmethod
    def parse(text: str) -> Conflict:
        """:meth:`text` read back (raises ValueError)."""
        topic, rest = text.split(" from ", 1)
        node, rest = rest.split(" gid ", 1)
        gid, since = rest.split(" since ", 1)
        return Conflict(topic, node, gid, since)


def conflict_values(conflicts: Sequence[Conflict]) -> list[tuple[str, str]]:
    """A status's conflict entry: none without a conflict, else every conflict in one value."""
    if not conflicts:
        return []
    return [(CONFLICT_KEY, _SEPARATOR.join(c.text() for c in conflicts))]


def parse_conflicts(values: Mapping[str, str]) -> tuple[Conflict, ...]:
    """The conflicts of a status's values (raises ValueError on a malformed one)."""
    text = values.get(CONFLICT_KEY)
    return () if not text else tuple(map(Conflict.parse, text.split(_SEPARATOR)))


@dataclass(frozen=True)
class PublisherNote:
    """A publisher the recorder saw on a topic of the run: its node, endpoint GID (hex), when
    it was first and last seen (UTC, ISO 8601), and whether the run started it
    (``expected``: the graph names its node as a publisher of the topic)."""

    topic: str
    node: str
    gid: str
    first_seen: str
    last_seen: str
    expected: bool

    def record(self) -> dict[str, str | bool]:
        """As the bag's metadata and metrics.json hold it."""
        return {"topic": self.topic, "node": self.node, "gid": self.gid,
                "first_seen": self.first_seen, "last_seen": self.last_seen,
                "expected": self.expected}
