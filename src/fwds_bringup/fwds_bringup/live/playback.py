"""Where a bag served live stands: play, pause, seek and speed over its messages, pure (no
server, no clock of its own: every call is given the wall time ``now``, s).

While playing, bag time runs ``speed`` times as fast as wall time from the last play, seek or
change of speed; :meth:`Playback.due` hands out every message logged up to the bag time
reached, once, in log-time order, and the bag time stops at the last message's (``ENDED``).
A seek moves to any time within the bag's (clamped), and the next message is the first logged
at or after it. Times are ns of the bag's log clock.
"""

from __future__ import annotations

import bisect
import enum
from collections.abc import Sequence
from dataclasses import dataclass

from fwds_bringup.bag.reader import BagMessage
from fwds_sim.wire.time import NS_PER_S

MIN_SPEED = 0.01
MAX_SPEED = 100.0
"""The speeds a client may ask for are clamped into these (a factor of real time)."""


class Status(enum.Enum):
    PLAYING = "playing"
    PAUSED = "paused"
    ENDED = "ended"


@dataclass
class Playback:
    """A bag's messages (log-time order) and where playback stands; starts paused at the
    first message."""

    messages: Sequence[BagMessage]
    speed: float = 1.0
    status: Status = Status.PAUSED

    def __post_init__(self) -> None:
        if not self.messages:
            raise ValueError("a playback needs messages")
        self._times = [m.log_ns for m in self.messages]
        self._next = 0
        self.time_ns = self._times[0]
        """The bag time reached (ns)."""
        self._anchor = (0.0, self.time_ns)
        self.speed = _clamped(self.speed)

    @property
    def start_ns(self) -> int:
        return self._times[0]

    @property
    def end_ns(self) -> int:
        return self._times[-1]

    def play(self, now: float) -> None:
        """Run on from where it stands (from the start again once ended)."""
        if self.status is Status.ENDED:
            self.seek(self.start_ns, now)
        self.status = Status.PLAYING
        self._anchor = (now, self.time_ns)

    def pause(self, now: float) -> None:
        if self.status is Status.PLAYING:
            self.time_ns = self._reached(now)
            self.status = Status.PAUSED

    def seek(self, time_ns: int, now: float) -> None:
        """Stand at ``time_ns`` (within the bag), the next message the first logged at or
        after it."""
        self.time_ns = min(max(int(time_ns), self.start_ns), self.end_ns)
        self._next = bisect.bisect_left(self._times, self.time_ns)
        if self.status is Status.ENDED:
            self.status = Status.PAUSED
        self._anchor = (now, self.time_ns)

    def set_speed(self, speed: float, now: float) -> None:
        if self.status is Status.PLAYING:
            self.time_ns = self._reached(now)
            self._anchor = (now, self.time_ns)
        self.speed = _clamped(speed)

    def due(self, now: float) -> list[BagMessage]:
        """The messages logged up to the bag time reached at ``now``, not handed out yet."""
        if self.status is not Status.PLAYING:
            return []
        self.time_ns = self._reached(now)
        end = bisect.bisect_right(self._times, self.time_ns, lo=self._next)
        taken = list(self.messages[self._next:end])
        self._next = end
        if self._next == len(self._times):
            self.time_ns = self.end_ns
            self.status = Status.ENDED
        return taken

    def wait(self, now: float) -> float | None:
        """Wall time (s) until the next message is due; None unless playing."""
        if self.status is not Status.PLAYING:
            return None
        ahead = self._times[self._next] - self._reached(now)
        return max(0.0, ahead / (self.speed * NS_PER_S))

    def _reached(self, now: float) -> int:
        wall, bag = self._anchor
        return min(bag + round((now - wall) * self.speed * NS_PER_S), self.end_ns)


def _clamped(speed: float) -> float:
    return min(max(float(speed), MIN_SPEED), MAX_SPEED)
