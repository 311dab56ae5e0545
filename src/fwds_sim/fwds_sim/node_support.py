"""Plumbing shared by the fwds nodes (docs/dds_stack.md): parameters, QoS, start gate,
stamp pairing, rejection counts and the ``main()`` skeleton.

Nothing here knows a node's job; the nodes (:mod:`fwds_sim.car_node`,
:mod:`fwds_sim.leader_node`, :mod:`fwds_controller.controller_node`) only convert messages and
call the library.
"""

from __future__ import annotations

import enum
import math
import re
import signal
import sys
import threading
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeGuard, TypeVar

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.utilities import ok, try_shutdown
from std_msgs.msg import Header, String

from fwds_kinematics.contract import READY_TOPIC, START_TOPIC
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.state import Limits, ModelKind, RobotParams
from fwds_sim.messages import BadMessageError, Rejections, RejectReason

EXIT_BAD_PARAMETER = 2
"""A node that refuses its parameters exits with this code (DESIGN.md: 2 = bad input)."""

ROS_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
"""A robot name: one ROS name token (it becomes a topic namespace)."""

FUTURE_TOLERANCE = 0.5
"""Realtime: a stamp more than this (s) ahead of the node's clock is rejected."""

GATE_POLL_PERIOD = 0.02
"""How often (s) the start gate checks its publishers' matches."""

SPIN_SLICE = 0.1
"""Longest wait (s) in one ``spin_once``: how soon :func:`run` notices a shutdown."""


class RunMode(enum.Enum):
    """How a run keeps time (docs/dds_stack.md)."""

    LOCKSTEP = "lockstep"
    """Sim time ``t_k = k dt``; a node acts on the inputs stamped with the step it waits for."""
    REALTIME = "realtime"
    """Wall-clock timers; stamps are wall time."""


# --- QoS (docs/dds_stack.md, "QoS") --------------------------------------------------------

def _reliable(depth: int, durability: DurabilityPolicy,
              deadline: Duration | None = None) -> QoSProfile:
    profile = QoSProfile(  # type: ignore[no-untyped-call]  # rclpy leaves __init__ untyped
        history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
        durability=durability)
    if deadline is not None:
        profile.deadline = deadline
    return profile


DATA_QOS = _reliable(100, DurabilityPolicy.VOLATILE)
"""Data topics: reliable, volatile, keep last 100."""
CLOCK_QOS = _reliable(10, DurabilityPolicy.VOLATILE)
"""``/clock``: reliable, volatile, keep last 10."""
GATE_QOS = _reliable(100, DurabilityPolicy.TRANSIENT_LOCAL)
"""``/fwds/ready`` and ``/fwds/start``: reliable, transient local, keep last 100."""


def deadline_qos(seconds: float) -> QoSProfile:
    """A data topic with a QoS deadline of ``seconds``.

    A subscription's requested deadline only matches publishers offering one no longer, so the
    publisher of a topic with a deadline (the leader posture in realtime) must offer one too.
    """
    return _reliable(100, DurabilityPolicy.VOLATILE, Duration(nanoseconds=round(seconds * 1e9)))


# --- parameters ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Range:
    """The numbers a parameter allows: from ``low`` to ``high``, a bound excluded when its
    ``*_open`` is set."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False

    def __contains__(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        below = value < self.high if self.high_open else value <= self.high
        return above and below

    def describe(self, infinite: bool) -> str:
        """What the range allows, for an error message."""
        kind = "a number" if infinite else "a finite number"
        low, high = math.isfinite(self.low), math.isfinite(self.high)
        if low and high:
            return (f"{kind} in {'(' if self.low_open else '['}{self.low:g}, "
                    f"{self.high:g}{')' if self.high_open else ']'}")
        if low:
            return f"{kind} {'>' if self.low_open else '>='} {self.low:g}"
        if high:
            return f"{kind} {'<' if self.high_open else '<='} {self.high:g}"
        return kind


ANY = Range()
POSITIVE = Range(0.0, low_open=True)
NON_NEGATIVE = Range(0.0)
STEER_ANGLE = Range(0.0, 0.5 * math.pi, low_open=True)
"""A steering limit (rad): (0, pi/2]."""


class Parameters:
    """Declares a node's parameters (with descriptors) and reads them typed and validated.

    Every parameter is declared read-only with dynamic typing, so a wrong type reaches the
    checks here and is reported as a :class:`ConfigError` naming the parameter, what it allows
    and what it found (rclpy would raise its own exception instead). An integer is accepted
    where a number is expected. ``default=None`` makes a parameter required.
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._declared: list[str] = []

    def error(self, name: str, allowed: str, found: object) -> ConfigError:
        """The error for parameter ``name``."""
        return ConfigError(self._node.get_name(), name, allowed, found)

    def _value(self, name: str, description: str, default: object, allowed: str) -> object:
        """Declare ``name`` and return its value (``None``: not set, nor defaulted)."""
        descriptor = ParameterDescriptor(description=description,
                                         additional_constraints=allowed,
                                         dynamic_typing=True, read_only=True)
        self._declared.append(name)
        return self._node.declare_parameter(name, default, descriptor).value

    def _declare(self, name: str, description: str, default: object, allowed: str) -> object:
        value = self._value(name, description, default, allowed)
        if value is None:
            raise self.error(name, f"{allowed} (required)", None)
        return value

    def string(self, name: str, description: str, default: str | None = None, *,
               choices: Sequence[str] | None = None,
               pattern: re.Pattern[str] | None = None, allowed: str = "a string") -> str:
        """A string; ``choices`` or ``pattern`` restrict it."""
        if choices is not None:
            allowed = "one of " + ", ".join(choices)
        value = self._declare(name, description, default, allowed)
        if (not isinstance(value, str) or (choices is not None and value not in choices)
                or (pattern is not None and not pattern.match(value))):
            raise self.error(name, allowed, value)
        return value

    def number(self, name: str, description: str, default: float | None = None,
               valid: Range = ANY, *, infinite: bool = False) -> float:
        """A float in ``valid``; infinities only when ``infinite``."""
        allowed = valid.describe(infinite)
        value = self._declare(name, description, default, allowed)
        if not _is_number(value):
            raise self.error(name, allowed, value)
        number = float(value)
        if math.isnan(number) or (math.isinf(number) and not infinite) or number not in valid:
            raise self.error(name, allowed, value)
        return number

    def integer(self, name: str, description: str, default: int | None = None, *,
                minimum: int = 0) -> int:
        """An integer >= ``minimum``."""
        allowed = f"an integer >= {minimum}"
        value = self._declare(name, description, default, allowed)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(name, allowed, value)
        return value

    def flag(self, name: str, description: str, default: bool) -> bool:
        """A boolean."""
        value = self._declare(name, description, default, "true or false")
        if not isinstance(value, bool):
            raise self.error(name, "true or false", value)
        return value

    def strings(self, name: str, description: str,
                default: Sequence[str] | None = None) -> tuple[str, ...]:
        """A string array; an empty one may come as unset, and then is the default."""
        allowed = "an array of strings"
        value = self._declare_array(name, description, default, allowed)
        if not all(isinstance(v, str) for v in value):
            raise self.error(name, allowed, value)
        return tuple(str(v) for v in value)

    def numbers(self, name: str, description: str, valid: Range = ANY, *,
                infinite: bool = False) -> tuple[float, ...]:
        """A required array of numbers, each in ``valid``."""
        allowed = f"an array of numbers, each {valid.describe(infinite)}"
        value = self._declare_array(name, description, None, allowed)
        numbers = [float(v) for v in value if _is_number(v)]
        if len(numbers) != len(value) or not all(
                not math.isnan(v) and (infinite or math.isfinite(v)) and v in valid
                for v in numbers):
            raise self.error(name, allowed, value)
        return tuple(numbers)

    def _declare_array(self, name: str, description: str, default: Sequence[object] | None,
                       allowed: str) -> list[object]:
        # rcl reads an empty YAML list as "not set": then the default applies (if any).
        value = self._value(name, description, None, allowed)
        if value is None:
            if default is None:
                raise self.error(name, f"{allowed} (required)", None)
            return list(default)
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise self.error(name, allowed, value)
        return list(value)

    def reject_unknown(self) -> None:
        """Refuse overrides (``-p`` or a params file) of parameters the node did not declare:
        a misspelt name would otherwise be ignored silently and its default used."""
        # rclpy keeps the overrides given to a node in this attribute (rclpy 7), no accessor.
        overrides = self._node._parameter_overrides
        unknown = sorted(name for name in overrides if not self._node.has_parameter(name))
        if unknown:
            raise self.error(unknown[0], "one of the declared parameters "
                             + ", ".join(sorted(self._declared)), overrides[unknown[0]].value)


def _is_number(value: object) -> TypeGuard[int | float]:
    return isinstance(value, int | float) and not isinstance(value, bool)


def read_robot(p: Parameters) -> RobotParams:
    """The robot description: ``model``, ``wheelbase``, ``wheel_radius``, ``limits.*``."""
    default = Limits()
    model = p.string("model", "car model: fwds (eq. 4) or conventional (eq. 2)", "fwds",
                     choices=[kind.value for kind in ModelKind])
    return RobotParams(
        ModelKind(model),
        p.number("wheelbase", "rear axle to front point d (m)", 0.5, POSITIVE),
        p.number("wheel_radius", "drive wheel radius r (m)", 0.05, POSITIVE),
        Limits(
            max_speed=p.number("limits.max_speed", "bound on |nu| (m/s)", default.max_speed,
                               POSITIVE),
            max_steer_rate=p.number("limits.max_steer_rate", "bound on |omega| (rad/s)",
                                    default.max_steer_rate, POSITIVE),
            max_steer=p.number("limits.max_steer", "bound on |phi| (rad), at most pi/2",
                               default.max_steer, STEER_ANGLE),
            jam_angle=p.number("limits.jam_angle",
                               "|phi| where a conventional car jams under drive (rad)",
                               default.jam_angle, STEER_ANGLE),
        ),
    )


@dataclass(frozen=True)
class Common:
    """The parameters every node has (docs/dds_stack.md, "Parameters")."""

    robot: str
    mode: RunMode
    dt: float
    """Lockstep integration step (s)."""
    rate_hz: float
    """Realtime rate (Hz)."""
    subscribers: dict[str, int]
    """Per published topic, the subscriptions to match before reporting ready (start gate)."""
    publishers: dict[str, int]
    """Per subscribed topic, the publishers to match before reporting ready (start gate)."""

    @property
    def period(self) -> float:
        """Realtime period ``1 / rate_hz`` (s)."""
        return 1.0 / self.rate_hz

    def check_topics(self, p: Parameters, published: Sequence[str],
                     subscribed: Sequence[str]) -> None:
        """Refuse gate counts for topics the node does not publish (``subscribers``) or
        subscribe (``publishers``): a misspelt topic would never be waited for."""
        for name, counts, topics in (("subscribers", self.subscribers, published),
                                     ("publishers", self.publishers, subscribed)):
            unknown = [topic for topic in counts if topic not in topics]
            if unknown:
                raise p.error(name, "topics among " + ", ".join(topics), unknown)


def _gate_counts(p: Parameters, name: str, description: str) -> dict[str, int]:
    counts: dict[str, int] = {}
    for entry in p.strings(name, description, default=()):
        topic, _, count = entry.rpartition("=")
        if not topic.startswith("/") or topic in counts or not count.isdigit():
            raise p.error(name, 'distinct entries "<topic>=<count>", count >= 0', entry)
        counts[topic] = int(count)
    return counts


def read_common(p: Parameters) -> Common:
    """``robot``, ``mode``, ``dt``, ``rate_hz``, ``subscribers``, ``publishers``. The node
    checks the gate's topics (:meth:`Common.check_topics`) once it knows its own."""
    robot = p.string("robot", "the robot's name (its topic namespace)", pattern=ROS_NAME,
                     allowed="a name of letters, digits and underscores, starting with a letter")
    mode = RunMode(p.string("mode", "lockstep (sim time, deterministic) or realtime",
                            RunMode.LOCKSTEP.value, choices=[m.value for m in RunMode]))
    dt = p.number("dt", "lockstep integration step (s)", 0.01, POSITIVE)
    rate_hz = p.number("rate_hz", "realtime rate (Hz)", 100.0, POSITIVE)
    subscribers = _gate_counts(p, "subscribers", "start gate: subscriptions each published "
                               "topic must have matched, as <topic>=<count>")
    publishers = _gate_counts(p, "publishers", "start gate: publishers each subscribed topic "
                              "must have matched, as <topic>=<count>")
    return Common(robot, mode, dt, rate_hz, subscribers, publishers)


# --- start gate ---------------------------------------------------------------------------

class StartGate:
    """docs/dds_stack.md, "Start gate", for one node.

    Polls until every publisher has matched its ``subscribers`` count and every subscription
    its ``publishers`` count, then publishes the node's name on ``/fwds/ready``; on
    ``/fwds/start`` (and not before it is ready) calls ``on_start`` once with the start header.
    Until then the node publishes nothing else, but it does take in messages: another node may
    start, and publish, before this one sees the start.
    """

    def __init__(self, node: Node, publishers: Iterable[Publisher],
                 subscriptions: Iterable[Subscription], common: Common,
                 on_start: Callable[[Header], None]) -> None:
        self._node = node
        self._waits: list[tuple[str, Callable[[], int], int]] = [
            (pub.topic_name, pub.get_subscription_count, common.subscribers.get(pub.topic_name, 0))
            for pub in publishers] + [
            (sub.topic_name, sub.get_publisher_count, common.publishers.get(sub.topic_name, 0))
            for sub in subscriptions]
        self._on_start = on_start
        self._start: Header | None = None
        self.ready = False
        self.started = False
        self._ready_pub = node.create_publisher(String, READY_TOPIC, GATE_QOS)
        self._start_sub = node.create_subscription(Header, START_TOPIC, self._take_start,
                                                   GATE_QOS)
        self._poll = node.create_timer(GATE_POLL_PERIOD, self._check)

    def missing(self) -> dict[str, tuple[int, int]]:
        """Topics whose endpoints have not all matched yet: topic -> (matched, required)."""
        return {topic: (matched(), n) for topic, matched, n in self._waits if matched() < n}

    def _check(self) -> None:
        if self.missing():
            return
        self._poll.cancel()  # type: ignore[no-untyped-call]
        self.ready = True
        self._ready_pub.publish(String(data=self._node.get_name()))
        self._node.get_logger().info(  # type: ignore[no-untyped-call]
            "ready: every publisher and subscription has matched")
        self._begin()

    def _take_start(self, msg: Header) -> None:
        self._start = msg
        self._begin()

    def _begin(self) -> None:
        if self.ready and self._start is not None and not self.started:
            self.started = True
            self._on_start(self._start)


# --- pairing by stamp, rejections -------------------------------------------------------------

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
    if stamp_ns - now_ns > FUTURE_TOLERANCE * 1e9:
        raise BadMessageError(RejectReason.FUTURE_STAMP,
                              f"{(stamp_ns - now_ns) / 1e9:.3f} s ahead of the clock")
    if now_ns - stamp_ns > max_age * 1e9:
        raise BadMessageError(RejectReason.STALE_STAMP,
                              f"{(now_ns - stamp_ns) / 1e9:.3f} s old (limit {max_age:g} s)")


# --- main() --------------------------------------------------------------------------------------

def run(node_factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """The body of every node's ``main()``: init, make the node, spin it with the
    EventsExecutor until SIGINT (Ctrl-C) or SIGTERM, clean up. Returns the exit code:
    :data:`EXIT_BAD_PARAMETER` if the node refused its parameters (the reason on stderr).

    The executor is spun in :data:`SPIN_SLICE` slices: rclpy 7.1.6's ``EventsExecutor.spin()``
    does not return when the context shuts down, ``spin_once`` does. The signals only ask for
    the stop, which happens between two slices: rclpy's own handlers would shut the context
    down while a callback may be publishing (which then raises), and Python's SIGINT handler
    would raise KeyboardInterrupt inside whichever callback runs.
    """
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda signum, frame: stop.set())
    rclpy.init(args=None if args is None else list(args),
               signal_handler_options=SignalHandlerOptions.NO)
    node: Node | None = None
    executor: Executor | None = None
    try:
        node = node_factory()
        executor = EventsExecutor()
        executor.add_node(node)
        node.get_logger().info(  # type: ignore[no-untyped-call]
            "spinning with the EventsExecutor")
        while ok() and not stop.is_set():
            executor.spin_once(timeout_sec=SPIN_SLICE)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_BAD_PARAMETER
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # The executor lets go of the node's entities before they are destroyed: destroying
        # them while it holds their event callbacks is the crash of ros2/rclpy#1644.
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()  # type: ignore[no-untyped-call]
        try_shutdown()
    return 0
