"""What a follower makes of the leader postures that reach it over a link that may delay,
duplicate, reorder, corrupt or lose them (:mod:`fwds_kinematics.link`), and a car of the
commands that reach it over its command link.

Stamps decide, not arrival order: a posture is taken only if it is newer than the newest one
taken; one with the same stamp is a duplicate and an older one is out of order, and both are
dropped (the caller counts them). No posture for longer than the stale timeout is "stale
input": the follower then slows to a stop (:func:`slow_to_stop`) and tracks again as soon as
a fresh posture arrives; a car without a command younger than its command timeout stops.
:class:`LinkedInput` is either view in the batch simulator, step by step. Stamps and ages are
integers (ns on the wire, steps in the batch), speeds in m/s.
"""

from __future__ import annotations

import enum
import math
from typing import Generic, TypeVar

import numpy as np

from fwds_kinematics.link import Delivery, InFlight, Link, LinkSpec
from fwds_kinematics.state import DriveInput, RobotParams

Value = TypeVar("Value")

STALE_TIMEOUT = 0.5
"""A follower without a leader posture younger than this (s) is on stale input; the leader
driver offers it as the posture's QoS deadline and rejects older leader states."""
COMMAND_TIMEOUT = 0.5
"""A car whose newest command is older than this (s) stops (a zero command), and says so."""
STOP_TIME = 1.0
"""A follower on stale input brakes from its top speed to rest in this long (s)."""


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
        """How old the newest input is at ``now_ns`` (in the stamps' unit); None before the
        first."""
        return None if self.stamp_ns is None else now_ns - self.stamp_ns

    def stale(self, now_ns: int, timeout_ns: int) -> bool:
        """Whether, at ``now_ns``, there is no input younger than ``timeout_ns``."""
        age = self.age_ns(now_ns)
        return age is None or age > timeout_ns


def stale_steps(timeout: float, dt: float) -> int:
    """The age in steps of ``dt`` (s) past which a posture is stale: the whole steps in
    ``timeout`` (s)."""
    return math.floor(timeout / dt + 1e-9)


def stop_decel(robot: RobotParams) -> float:
    """How hard (m/s^2) ``robot`` brakes on stale input: from its top speed to rest in
    :data:`STOP_TIME`."""
    return float(robot.limits.max_speed) / STOP_TIME


def slow_to_stop(command: DriveInput, max_decel: float, period: float) -> DriveInput:
    """The next command of a follower on stale input: the drive speed one ``period`` (s) of
    ``max_decel`` (m/s^2) closer to 0, without changing sign, and no steering (fields may be
    arrays)."""
    nu = np.asarray(command.nu, dtype=np.float64)
    return DriveInput(np.copysign(np.maximum(np.abs(nu) - max_decel * period, 0.0), nu),
                      np.zeros_like(nu))


class LinkedInput(Generic[Value]):
    """What comes of a stream sent through one link, in the batch simulator (the leader's
    broadcast to a follower, or a controller's commands to its car): the value sent at step
    ``k`` is message ``k`` of the link's stream ``stream``, sent at ``t_k = k dt``; at step
    ``k`` the receiver takes every copy due by then (a copy arriving at ``t`` is there from the
    first step at or after it), in the order they arrive, and keeps the newest by stamp.
    Counts what it dropped: duplicates, overtaken copies and corrupted ones (refused, as the
    node's validation refuses them: each :class:`CorruptionKind` is made to be caught)."""

    def __init__(self, spec: LinkSpec, stream: int, dt: float) -> None:
        self.spec = spec
        self._link = Link(spec, stream)
        self._dt = dt
        self._sent: list[Value] = []
        self._in_flight = InFlight(dt)
        self.newest = NewestInput[Value]()
        self.received: list[Delivery] = []
        """Every copy received, in the order received."""
        self.duplicates = 0
        self.out_of_order = 0
        self.corrupted = 0

    def broadcast(self, value: Value) -> None:
        """The value of the next step goes out over the link."""
        index = len(self._sent)
        self._sent.append(value)
        self._in_flight.put(self._link.send(index * self._dt))

    def receive(self, k: int) -> None:
        """Take what has arrived by step ``k``."""
        for copy in self._in_flight.due(k):
            self.received.append(copy)
            if copy.corrupted:
                self.corrupted += 1
                continue
            freshness = self.newest.offer(copy.index, self._sent[copy.index])
            self.duplicates += freshness is Freshness.DUPLICATE
            self.out_of_order += freshness is Freshness.OUT_OF_ORDER

    def stale(self, k: int, timeout: float) -> bool:
        """Whether at step ``k`` the newest value taken is older than ``timeout`` (s)."""
        return self.newest.stale(k, stale_steps(timeout, self._dt))

    def age(self, k: int) -> float:
        """How old (s) the newest value taken is at step ``k``; NaN before the first."""
        steps = self.newest.age_ns(k)
        return math.nan if steps is None else steps * self._dt
