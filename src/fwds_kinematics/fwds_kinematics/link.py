"""An imperfect link: what becomes of a stream of messages sent over it.

A pure, seeded model of one link (the leader's posture to one follower, or a controller's
commands to its car). Message ``i`` of the stream, sent at ``t_i`` (s, sim time), is lost or
arrives once, or twice when duplicated, each copy after the fixed ``delay`` plus its own
``jitter`` draw plus, when it is held back to reorder, ``reorder_delay``; a message can arrive
corrupted. Losses are independent (``loss``), bursty (``bursts``: a Gilbert-Elliott chain
with a good and a bad state), or due to an outage (``outages``: a window in which nothing is
sent or delivered).

Every random draw for message ``i`` is a SplitMix64 output keyed by ``(seed, stream, i)``
(``stream`` tells apart links that share a spec: each follower's), in plain integers, so the
outcome of message ``i`` is the same whether a whole stream is processed in one call (the
batch simulator) or message by message (a link node over DDS), on any machine, and the draws
of one kind of impairment do not move when another is switched on or off (the loss pattern
does not change with the delay). The burst chain is the one state carried from message to
message. Times in s.
"""

from __future__ import annotations

import enum
import heapq
import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

from fwds_kinematics.errors import ConfigError

_SOURCE = "link"
"""What a :class:`ConfigError` of this module names as its source (a caller re-raises it
naming its file and the link's place in it)."""


class JitterKind(enum.Enum):
    """How a copy's extra delay is drawn (each truncated to ``[0, bound]``)."""

    UNIFORM = "uniform"
    """Uniform on ``[0, scale]``."""
    NORMAL = "normal"
    """The absolute value of a normal of standard deviation ``scale``."""
    EXPONENTIAL = "exponential"
    """Exponential of mean ``scale``."""


class CorruptionKind(enum.Enum):
    """How a corrupted message is damaged (:mod:`fwds_sim.wire` applies it to the bytes)."""

    NAN = "nan"
    """One of its numbers set to NaN."""
    BITS = "bits"
    """A bit flipped in a joint name, so that a receiver can tell (a missing joint): CDR
    carries no checksum, and a flip inside a number would pass for a value."""


def _probability(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ConfigError(_SOURCE, name, "a probability in [0, 1]", value)


def _duration(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0.0):
        raise ConfigError(_SOURCE, name, "a finite time >= 0 (s)", value)


@dataclass(frozen=True)
class Jitter:
    """A copy's random extra delay: a :class:`JitterKind` of ``scale`` (s), at most ``bound``."""

    kind: JitterKind
    scale: float
    bound: float

    def __post_init__(self) -> None:
        _duration("jitter.scale", self.scale)
        _duration("jitter.bound", self.bound)

    def draw(self, u: float, v: float) -> float:
        """One extra delay (s) from two uniform draws in ``[0, 1)`` (by inverse transform; the
        normal's absolute value by Box-Muller)."""
        if self.kind is JitterKind.UNIFORM:
            value = self.scale * u
        elif self.kind is JitterKind.NORMAL:
            value = self.scale * math.sqrt(-2.0 * math.log1p(-u)) * abs(math.cos(2.0 * math.pi * v))
        else:
            value = -self.scale * math.log1p(-u)
        return min(value, self.bound)


_MASK = (1 << 64) - 1
SPLITMIX_GAMMA = 0x9E3779B97F4A7C15
"""SplitMix64's increment (the golden ratio in 64 bits)."""


def splitmix64(z: int) -> int:
    """SplitMix64's output function of a 64-bit state."""
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def draws(seed: int, stream: int, index: int, count: int) -> list[int]:
    """``count`` 64-bit draws for message ``index`` of link ``stream`` under ``seed``: the
    SplitMix64 sequence from a state keyed by the three."""
    state = seed
    for key in (stream, index):  # the state after seed, then the link, then the message
        state = splitmix64((splitmix64((state + SPLITMIX_GAMMA) & _MASK) + key) & _MASK)
    return [splitmix64((state + (j + 1) * SPLITMIX_GAMMA) & _MASK) for j in range(count)]


def _uniform(draw: int) -> float:
    """A 64-bit draw as a float in ``[0, 1)`` (its top 53 bits)."""
    return (draw >> 11) * 2.0**-53


@dataclass(frozen=True)
class Bursts:
    """Gilbert-Elliott loss: from the good state to the bad with probability ``p`` per
    message, back with ``r``; a message is lost with ``loss_good`` or ``loss_bad``."""

    p: float
    r: float
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        for name in ("p", "r", "loss_good", "loss_bad"):
            _probability(f"bursts.{name}", getattr(self, name))

    @property
    def bad_fraction(self) -> float:
        """The chain's long-run share of messages sent in the bad state."""
        return self.p / (self.p + self.r) if self.p + self.r > 0.0 else 0.0


@dataclass(frozen=True)
class LinkSpec:
    """One link's impairments; the default is a perfect link.

    ``delay`` (s) is fixed; ``jitter`` adds each copy's own draw; ``loss`` is independent loss;
    ``bursts`` bursty loss; ``duplicate`` the probability of a second copy; ``reorder`` that of
    holding a copy back by ``reorder_delay`` (s), so that later messages overtake it;
    ``corrupt`` that of damaging the message (both copies alike), as ``corruption`` says;
    ``outages`` are ``(t_start, t_end)`` windows (s) in which nothing is sent or delivered;
    ``seed`` makes it reproducible. Raises :class:`ConfigError` naming the field for a value
    outside what it allows.
    """

    delay: float = 0.0
    jitter: Jitter | None = None
    loss: float = 0.0
    bursts: Bursts | None = None
    duplicate: float = 0.0
    reorder: float = 0.0
    reorder_delay: float = 0.0
    corrupt: float = 0.0
    corruption: CorruptionKind = CorruptionKind.NAN
    outages: tuple[tuple[float, float], ...] = ()
    seed: int = 0

    def __post_init__(self) -> None:
        _duration("delay", self.delay)
        _duration("reorder_delay", self.reorder_delay)
        for name in ("loss", "duplicate", "reorder", "corrupt"):
            _probability(name, getattr(self, name))
        for i, (start, end) in enumerate(self.outages):
            if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start <= end):
                raise ConfigError(_SOURCE, f"outages[{i}]", "[t_start, t_end] with "
                                  "0 <= t_start <= t_end (s)", [start, end])
        if not 0 <= self.seed < 2**63:
            raise ConfigError(_SOURCE, "seed", "an integer in [0, 2^63)", self.seed)

    @property
    def perfect(self) -> bool:
        """Whether every message arrives at once, intact, in order, exactly once."""
        return self == LinkSpec(seed=self.seed)

    def down(self, t: float) -> bool:
        """Whether ``t`` (s) falls in an outage."""
        return any(start <= t <= end for start, end in self.outages)


COMMAND_STREAMS = 1 << 32
"""Follower ``i``'s command link is stream ``COMMAND_STREAMS + i`` (its posture link is
stream ``i``): the two links of one follower draw apart even when they share a spec."""


@dataclass(frozen=True)
class Links:
    """A formation's links: each follower's leader-posture link and command link (controller
    to car) by name (a follower not named has perfect ones), and how far (s) a follower
    predicts the leader's posture forward to make up for a posture's age
    (:mod:`fwds_kinematics.prediction`; 0: it does not)."""

    posture: Mapping[str, LinkSpec] = field(default_factory=dict)
    prediction_horizon: float = 0.0
    command: Mapping[str, LinkSpec] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _duration("prediction_horizon", self.prediction_horizon)

    def of(self, follower: str) -> LinkSpec:
        """``follower``'s posture link."""
        return self.posture.get(follower, LinkSpec())

    def command_of(self, follower: str) -> LinkSpec:
        """``follower``'s command link."""
        return self.command.get(follower, LinkSpec())

    @property
    def impaired_postures(self) -> list[str]:
        """The followers whose posture link is not perfect, by name."""
        return [name for name, spec in self.posture.items() if not spec.perfect]

    @property
    def impaired_commands(self) -> list[str]:
        """The followers whose command link is not perfect, by name."""
        return [name for name, spec in self.command.items() if not spec.perfect]

    @property
    def impaired(self) -> list[str]:
        """The followers with a link that is not perfect, by name."""
        commands = self.impaired_commands
        return [*self.impaired_postures,
                *(name for name in commands if name not in self.impaired_postures)]


class Fate(enum.Enum):
    """What became of a message."""

    DELIVERED = "delivered"
    LOST = "lost"
    """Independent or burst loss."""
    OUTAGE = "outage"
    """Sent, or due to arrive, during an outage."""


@dataclass(frozen=True)
class Delivery:
    """One copy of message ``index`` arriving at ``arrival`` (s); ``copy`` 0 is the original,
    1 the duplicate; a ``corrupted`` one carries ``damage``, the seed of its damage."""

    index: int
    arrival: float
    copy: int = 0
    corrupted: bool = False
    damage: int = 0

    def step(self, dt: float) -> int:
        """The first step ``k`` (``t_k = k dt``) at which it is there to use: a message sent at
        ``t_k`` with no delay is used at step ``k``."""
        return math.ceil(self.arrival / dt - 1e-9)


@dataclass(frozen=True)
class Outcome:
    """What became of one message: its fate and the copies that arrive (none if lost)."""

    fate: Fate
    deliveries: tuple[Delivery, ...] = ()
    held_back: bool = False
    duplicated: bool = False


class Link:
    """One link over one stream of messages, number ``stream`` among the links that share
    ``spec``: :meth:`send` each message in order (the burst chain is the state it carries);
    :attr:`fates` counts the messages by what became of them."""

    def __init__(self, spec: LinkSpec, stream: int = 0) -> None:
        if stream < 0:
            raise ConfigError(_SOURCE, "stream", "an integer >= 0", stream)
        self.spec = spec
        self.stream = stream
        self.fates: Counter[Fate] = Counter()
        self._bad = False
        self._next = 0

    def send(self, sent_at: float) -> Outcome:
        """Message number :attr:`next_index`, sent at ``sent_at`` (s): what becomes of it."""
        spec, index = self.spec, self._next
        self._next += 1
        # Always all drawn, in this order, so that no impairment moves another's pattern.
        raw = draws(spec.seed, self.stream, index, 11)
        lose, turn, burst, hold, twice, damage, *jitter = (_uniform(d) for d in raw[:10])
        extra = [spec.jitter.draw(jitter[2 * c], jitter[2 * c + 1]) if spec.jitter else 0.0
                 for c in range(2)]
        damage_seed = raw[10] >> 32
        bad = self._bad
        if spec.bursts is not None:
            self._bad = bool(turn >= spec.bursts.r) if bad else bool(turn < spec.bursts.p)
        burst_lost = spec.bursts is not None and burst < (
            spec.bursts.loss_bad if bad else spec.bursts.loss_good)
        if spec.down(sent_at):
            return self._count(Outcome(Fate.OUTAGE))
        if lose < spec.loss or burst_lost:
            return self._count(Outcome(Fate.LOST))
        held = bool(hold < spec.reorder)
        corrupted = bool(damage < spec.corrupt)
        copies = 2 if twice < spec.duplicate else 1
        arrivals = [sent_at + spec.delay + extra[c] + (spec.reorder_delay if held else 0.0)
                    for c in range(copies)]
        deliveries = tuple(Delivery(index, at, c, corrupted, damage_seed if corrupted else 0)
                           for c, at in enumerate(arrivals) if not spec.down(at))
        if not deliveries:
            return self._count(Outcome(Fate.OUTAGE))
        return self._count(Outcome(Fate.DELIVERED, deliveries, held, len(deliveries) > 1))

    @property
    def next_index(self) -> int:
        """The index the next message sent gets."""
        return self._next

    def _count(self, outcome: Outcome) -> Outcome:
        self.fates[outcome.fate] += 1
        return outcome


def deliver_all(spec: LinkSpec, sent_at: list[float], stream: int = 0) -> list[Delivery]:
    """Every copy that arrives of a whole stream sent at ``sent_at`` (s, in order), in the
    order they arrive (ties: by message, then copy)."""
    link = Link(spec, stream)
    copies = [d for t in sent_at for d in link.send(t).deliveries]
    return sorted(copies, key=lambda d: (d.arrival, d.index, d.copy))


def dropped(spec: LinkSpec, sent_at: list[float], stream: int = 0) -> list[bool]:
    """Whether the link drops each message of a stream sent at ``sent_at`` (s, in order),
    every copy: its draws are keyed by message, so this replays the link's own outcome."""
    link = Link(spec, stream)
    return [not link.send(t).deliveries for t in sent_at]


class InFlight:
    """The copies on their way over a link, by the step they arrive in (steps of ``dt``):
    :meth:`put` what a message became, :meth:`due` what has arrived by a step. Copies due in
    the same step come out in the order they arrive (ties: by message, then copy), the order
    the batch simulator takes them in and a link node republishes them in."""

    def __init__(self, dt: float) -> None:
        self._dt = dt
        self._due: list[tuple[int, float, int, int, Delivery]] = []

    def put(self, outcome: Outcome) -> None:
        """Send on its way every copy of a message that arrives."""
        for copy in outcome.deliveries:
            heapq.heappush(self._due, (copy.step(self._dt), copy.arrival, copy.index, copy.copy,
                                       copy))

    def due(self, k: int) -> list[Delivery]:
        """The copies that have arrived by step ``k`` and were not taken before."""
        arrived = []
        while self._due and self._due[0][0] <= k:
            arrived.append(heapq.heappop(self._due)[-1])
        return arrived

    def __len__(self) -> int:
        return len(self._due)
