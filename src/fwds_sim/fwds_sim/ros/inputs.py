"""Input pairing and rejection: a node's inputs matched by stamp, its rejected messages counted
by reason, realtime stamps checked against the node's clock, and what comes over a link node:
its copies matched to the steps it delivered them in, taken by stamp.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Iterable
from typing import Generic, Protocol, TypeVar

from rclpy.node import Node

from fwds_kinematics.leader_input import Freshness, NewestInput
from fwds_sim.wire.errors import BadMessageError, Rejections, RejectReason
from fwds_sim.wire.time import NS_PER_S

FUTURE_TOLERANCE = 0.5
"""Realtime: a stamp more than this (s) ahead of the node's clock is rejected."""


T = TypeVar("T")


class StampPairing(Generic[T]):
    """The latest message per input, per stamp; a stamp is complete when every input has one.

    :meth:`put` returns the complete set (and forgets it); at most ``capacity`` incomplete
    stamps are held, the oldest dropped first (counted in :attr:`dropped`).
    """

    def __init__(self, inputs: Iterable[str], capacity: int = 8) -> None:
        self._inputs = frozenset(inputs)
        self._capacity = capacity
        self._slots: dict[int, dict[str, T]] = {}
        self.dropped = 0

    def put(self, key: str, stamp_ns: int, value: T) -> dict[str, T] | None:
        """Hold ``value`` as input ``key`` at ``stamp_ns``; the inputs if that completes it."""
        if key not in self._inputs:
            msg = f"{key!r} is not one of the inputs {sorted(self._inputs)}"
            raise KeyError(msg)
        slot = self._slots.setdefault(stamp_ns, {})
        slot[key] = value
        if len(slot) == len(self._inputs):
            return self._slots.pop(stamp_ns)
        while len(self._slots) > self._capacity:
            del self._slots[min(self._slots)]
            self.dropped += 1
        return None


class RejectionCounter:
    """Rejected messages per reason; each rejection is logged (throttled)."""

    def __init__(self, node: Node) -> None:
        self._logger = node.get_logger()  # type: ignore[no-untyped-call]
        self._counts: Counter[RejectReason] = Counter()

    def reject(self, what: str, error: BadMessageError) -> None:
        """Count ``error`` for the message ``what`` (a topic name)."""
        self._counts[error.reason] += 1
        self._logger.warning(f"rejected {what}: {error}", throttle_duration_sec=1.0)

    def counts(self) -> Rejections:
        """A copy of the counts so far."""
        return dict(self._counts)


def check_realtime_stamp(stamp_ns: int, now_ns: int, max_age: float) -> None:
    """Realtime: refuse a stamp more than :data:`FUTURE_TOLERANCE` ahead of ``now_ns`` or more
    than ``max_age`` (s) behind it."""
    if stamp_ns - now_ns > FUTURE_TOLERANCE * NS_PER_S:
        raise BadMessageError(RejectReason.FUTURE_STAMP,
                              f"{(stamp_ns - now_ns) / NS_PER_S:.3f} s ahead of the clock")
    if now_ns - stamp_ns > max_age * NS_PER_S:
        raise BadMessageError(RejectReason.STALE_STAMP,
                              f"{(now_ns - stamp_ns) / NS_PER_S:.3f} s old (limit {max_age:g} s)")


def check_input_stamp(stamp_ns: int, expected: tuple[int, int] | None,
                      now_ns: Callable[[], int], max_age: float) -> None:
    """An input's stamp: in lockstep ``expected`` is ``(step, its stamp in ns)`` and only that
    stamp passes; in realtime (None) it must be fresh (:func:`check_realtime_stamp`) by the
    clock ``now_ns``, read only then (a clock read is a few percent of a lockstep node's time)."""
    if expected is None:
        check_realtime_stamp(stamp_ns, now_ns(), max_age)
    elif stamp_ns != expected[1]:
        raise BadMessageError(RejectReason.WRONG_STAMP,
                              f"stamp {stamp_ns} ns, waiting for step {expected[0]} "
                              f"({expected[1]} ns)")


_DROPPED = {Freshness.DUPLICATE: RejectReason.DUPLICATE,
            Freshness.OUT_OF_ORDER: RejectReason.OUT_OF_ORDER}


def refuse_not_newer(freshness: Freshness, what: str, stamp_ns: int) -> None:
    """Refuse an input (a ``what``) that was not newer than the newest taken: a duplicate or
    one overtaken on the way (:class:`fwds_kinematics.leader_input.NewestInput`)."""
    if freshness is not Freshness.NEWER:
        raise BadMessageError(_DROPPED[freshness], f"{what} stamped {stamp_ns} ns is not newer "
                              "than the newest taken")


class StepCopies(Generic[T]):
    """Lockstep over a link node: the copies it delivered, matched to the steps it delivered
    them in. The link publishes step ``k``'s copies, then its status stamped ``t_k`` saying
    how many; each topic comes in order, but the two may interleave at a receiver, so the
    copies wait in order until a status accounts for them. :meth:`copy` and :meth:`status`
    return the steps that are now complete, as ``(stamp in ns, their copies in order)``."""

    def __init__(self) -> None:
        self._copies: deque[T] = deque()
        self._steps: deque[tuple[int, int]] = deque()

    def copy(self, value: T) -> list[tuple[int, list[T]]]:
        """One copy, as it came."""
        self._copies.append(value)
        return self._complete()

    def status(self, stamp_ns: int, delivered: int) -> list[tuple[int, list[T]]]:
        """The link's status of the step stamped ``stamp_ns``: it delivered ``delivered``."""
        self._steps.append((stamp_ns, delivered))
        return self._complete()

    def rest(self) -> list[T]:
        """The copies no status accounted for (a run cut short), and forget them."""
        rest = list(self._copies)
        self._copies.clear()
        return rest

    def _complete(self) -> list[tuple[int, list[T]]]:
        done = []
        while self._steps and len(self._copies) >= self._steps[0][1]:
            stamp_ns, count = self._steps.popleft()
            done.append((stamp_ns, [self._copies.popleft() for _ in range(count)]))
        return done


class Stamped(Protocol):
    """A parsed input with its stamp (ns)."""

    @property
    def stamp_ns(self) -> int: ...


S = TypeVar("S", bound=Stamped)


def take_by_step(newest: NewestInput[S], copies: Iterable[S | None], dt: float, what: str,
                 rejections: RejectionCounter, topic: str) -> None:
    """Lockstep over a link: offer a step's copies (None: one refused already) to ``newest``
    in order, keyed by the step their stamp is (``t_k = k dt``, s); a duplicate or one
    overtaken on the way is refused and counted (as a ``what`` on ``topic``)."""
    for copy in copies:
        if copy is None:
            continue
        try:
            refuse_not_newer(newest.offer(round(copy.stamp_ns / (dt * NS_PER_S)), copy), what,
                             copy.stamp_ns)
        except BadMessageError as error:
            rejections.reject(topic, error)
