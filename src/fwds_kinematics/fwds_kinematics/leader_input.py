"""What a follower makes of the leader postures that reach it over a link that may delay,
duplicate or reorder them (:mod:`fwds_kinematics.link`).

Stamps decide, not arrival order: a posture is taken only if it is newer than the newest one
taken; one with the same stamp is a duplicate and an older one is out of order, and both are
dropped (the caller counts them). No posture for longer than the stale timeout is "stale
input": the follower then slows to a stop (:func:`slow_to_stop`) and tracks again as soon as
a fresh posture arrives. Stamps and ages in integer ns (the wire's), speeds in m/s.
"""

from __future__ import annotations

import enum
import math
from typing import Generic, TypeVar

from fwds_kinematics.state import DriveInput

Value = TypeVar("Value")


class Freshness(enum.Enum):
    """A posture against the newest one taken before it."""

    NEWER = "newer"
    """Taken: the first, or stamped after the newest."""
    DUPLICATE = "duplicate"
    """Stamped as the newest: dropped."""
    OUT_OF_ORDER = "out_of_order"
    """Stamped before the newest: overtaken on the way, dropped."""


class NewestInput(Generic[Value]):
    """The newest input taken (its stamp and value, whatever the caller keeps of it)."""

    def __init__(self) -> None:
        self.stamp_ns: int | None = None
        self.value: Value | None = None

    def offer(self, stamp_ns: int, value: Value) -> Freshness:
        """Take ``value`` stamped ``stamp_ns`` if it is newer than the newest; say which."""
        if self.stamp_ns is not None and stamp_ns <= self.stamp_ns:
            return Freshness.DUPLICATE if stamp_ns == self.stamp_ns else Freshness.OUT_OF_ORDER
        self.stamp_ns, self.value = stamp_ns, value
        return Freshness.NEWER

    def age_ns(self, now_ns: int) -> int | None:
        """How old the newest input is at ``now_ns`` (ns); None before the first."""
        return None if self.stamp_ns is None else now_ns - self.stamp_ns

    def stale(self, now_ns: int, timeout_ns: int) -> bool:
        """Whether, at ``now_ns``, there is no input younger than ``timeout_ns``."""
        age = self.age_ns(now_ns)
        return age is None or age > timeout_ns


def slow_to_stop(command: DriveInput, max_decel: float, period: float) -> DriveInput:
    """The next command of a follower on stale input: the drive speed one ``period`` (s) of
    ``max_decel`` (m/s^2) closer to 0, without changing sign, and no steering."""
    nu = float(command.nu)
    return DriveInput.of(math.copysign(max(abs(nu) - max_decel * period, 0.0), nu), 0.0)
