"""Node parameters: declared with their ranges, read once, and refused with a message naming the
parameter and what is allowed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TypeGuard

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.obstacles import CircleObstacle, Obstacle, PolygonObstacle
from fwds_kinematics.state import Limits, ModelKind, RobotParams
from fwds_sim.ros.qos import profile
from fwds_sim.wire.contract import ROS_NAME, RunMode
from fwds_sim.wire.qos import (
    DEFAULT_REALTIME,
    DEFAULT_REALTIME_DEPTH,
    DEFAULT_REALTIME_INPUTS,
    QOS,
    QosKind,
    QosSpec,
    RealtimeInputs,
    RealtimeQos,
)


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
        self.live: dict[str, Range | tuple[str, ...]] = {}
        """The parameters declared settable while the node runs, with their ranges (a
        string's: its choices)."""

    def error(self, name: str, allowed: str, found: object) -> ConfigError:
        """The error for parameter ``name``."""
        return ConfigError(self._node.get_name(), name, allowed, found)

    def _value(self, name: str, description: str, default: object, allowed: str,
               live: Range | tuple[str, ...] | None = None) -> object:
        """Declare ``name`` and return its value (``None``: not set, nor defaulted); read-only
        unless ``live`` gives the range it may be set to while the node runs (a closed finite
        range is also the descriptor's, which ``ros2 param describe`` shows)."""
        descriptor = ParameterDescriptor(description=description,
                                         additional_constraints=allowed,
                                         dynamic_typing=True, read_only=live is None)
        if live is not None:
            self.live[name] = live
            if isinstance(live, Range) and (math.isfinite(live.low) and math.isfinite(live.high)
                    and not (live.low_open or live.high_open)):
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=live.low, to_value=live.high, step=0.0)]
        self._declared.append(name)
        return self._node.declare_parameter(name, default, descriptor).value

    def _declare(self, name: str, description: str, default: object, allowed: str,
                 live: Range | tuple[str, ...] | None = None) -> object:
        value = self._value(name, description, default, allowed, live)
        if value is None:
            raise self.error(name, f"{allowed} (required)", None)
        return value

    def string(self, name: str, description: str, default: str | None = None, *,
               choices: Sequence[str] | None = None,
               pattern: re.Pattern[str] | None = None, allowed: str = "a string",
               live: bool = False) -> str:
        """A string; ``choices`` or ``pattern`` restrict it; settable while the node runs,
        to one of ``choices``, when ``live``."""
        if choices is not None:
            allowed = "one of " + ", ".join(choices)
        value = self._declare(name, description, default, allowed,
                              tuple(choices) if live and choices is not None else None)
        if (not isinstance(value, str) or (choices is not None and value not in choices)
                or (pattern is not None and not pattern.match(value))):
            raise self.error(name, allowed, value)
        return value

    def number(self, name: str, description: str, default: float | None = None,
               valid: Range = ANY, *, infinite: bool = False, live: bool = False) -> float:
        """A float in ``valid``; infinities only when ``infinite``; settable while the node
        runs when ``live`` (the node checks such a value with :func:`checked_number`)."""
        allowed = valid.describe(infinite)
        value = self._declare(name, description, default, allowed, valid if live else None)
        number = checked_number(value, valid, infinite)
        if number is None:
            raise self.error(name, allowed, value)
        return number

    def integers(self, name: str, description: str, *, minimum: int = 0,
                 default: Sequence[int] = ()) -> tuple[int, ...]:
        """An array of integers, each >= ``minimum`` (an empty one may come as unset)."""
        allowed = f"an array of integers, each >= {minimum}"
        value = self._declare_array(name, description, default, allowed)
        if not all(isinstance(v, int) and not isinstance(v, bool) and v >= minimum
                   for v in value):
            raise self.error(name, allowed, value)
        return tuple(int(v) for v in value)  # type: ignore[call-overload]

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
                infinite: bool = False,
                default: Sequence[float] | None = None) -> tuple[float, ...]:
        """An array of numbers, each in ``valid``; required unless it has a ``default`` (an
        empty one may come as unset, and then is the default)."""
        allowed = f"an array of numbers, each {valid.describe(infinite)}"
        value = self._declare_array(name, description, default, allowed)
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


def checked_number(value: object, valid: Range, infinite: bool = False) -> float | None:
    """``value`` as a float if it is a number in ``valid`` (infinities only when ``infinite``),
    else None."""
    if not _is_number(value):
        return None
    number = float(value)
    if math.isnan(number) or (math.isinf(number) and not infinite) or number not in valid:
        return None
    return number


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


def read_engine(p: Parameters) -> Engine:
    """``engine``: which step functions the node calls (numba: the compiled kernels the batch
    simulator runs; numpy: the reference), :func:`fwds_kinematics.compiled.engine.stepper`."""
    return Engine(p.string("engine", "the kinematics' step functions: numba (compiled) or "
                           "numpy", DEFAULT_ENGINE.value, choices=[e.value for e in Engine]))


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
    realtime: RealtimeQos = DEFAULT_REALTIME
    """Realtime: how the data topics are written and read."""
    sources: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Per guarded subscribed topic, the nodes (fully qualified) trusted to publish it; a
    message from any other publisher is refused (:mod:`fwds_sim.ros.origin`)."""

    @property
    def input_spec(self) -> QosSpec:
        """The QoS of the node's data subscriptions: :attr:`QosKind.DATA` in lockstep (every
        step's message is needed), as ``realtime`` says in realtime."""
        return QOS[QosKind.DATA] if self.mode is RunMode.LOCKSTEP else self.realtime.reader

    @property
    def output_spec(self) -> QosSpec:
        """The QoS of the node's data publishers (lockstep: :attr:`QosKind.DATA`)."""
        return QOS[QosKind.DATA] if self.mode is RunMode.LOCKSTEP else self.realtime.writer

    @property
    def input_qos(self) -> QoSProfile:
        """:attr:`input_spec` as an rclpy profile."""
        return profile(self.input_spec)

    @property
    def output_qos(self) -> QoSProfile:
        """:attr:`output_spec` as an rclpy profile."""
        return profile(self.output_spec)

    @property
    def period(self) -> float:
        """Realtime period ``1 / rate_hz`` (s)."""
        return 1.0 / self.rate_hz

    def check_topics(self, p: Parameters, published: Sequence[str],
                     subscribed: Sequence[str]) -> None:
        """Refuse gate counts for topics the node does not publish (``subscribers``) or
        subscribe (``publishers``): a misspelt topic would never be waited for."""
        for name, counts, topics in (("subscribers", self.subscribers, published),
                                     ("publishers", self.publishers, subscribed),
                                     ("sources", self.sources, subscribed)):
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


def _sources(p: Parameters) -> dict[str, tuple[str, ...]]:
    sources: dict[str, tuple[str, ...]] = {}
    allowed = 'distinct entries "<topic>=<node>[,<node>...]", each node fully qualified'
    for entry in p.strings("sources", "the nodes trusted to publish each guarded subscribed "
                           "topic, as <topic>=</node>[,</node>...]", default=()):
        topic, _, names = entry.partition("=")
        nodes = tuple(names.split(","))
        if (not topic.startswith("/") or topic in sources
                or not all(re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", n) for n in nodes)):
            raise p.error("sources", allowed, entry)
        sources[topic] = nodes
    return sources


def read_common(p: Parameters) -> Common:
    """``robot``, ``mode``, ``dt``, ``rate_hz``, ``subscribers``, ``publishers``,
    ``realtime_inputs``, ``realtime_depth``, ``sources``. The node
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
    reading = RealtimeInputs(p.string("realtime_inputs", "realtime: how data topics are read",
                                      DEFAULT_REALTIME_INPUTS.value,
                                      choices=[r.value for r in RealtimeInputs]))
    depth = p.integer("realtime_depth", "realtime: keep-last depth of the data topics",
                      DEFAULT_REALTIME_DEPTH, minimum=1)
    return Common(robot, mode, dt, rate_hz, subscribers, publishers,
                  RealtimeQos(reading, depth), _sources(p))


def read_obstacles(p: Parameters) -> tuple[Obstacle, ...]:
    """``obstacles.circles`` (x, y, radius of each, m), ``obstacles.polygons`` (x, y of every
    vertex, m) and ``obstacles.polygon_sizes`` (vertices of each polygon); none unset."""
    circles = p.numbers("obstacles.circles", "x, y, radius (m) of each circle", default=())
    corners = p.numbers("obstacles.polygons", "x, y (m) of each polygon's vertices",
                        default=())
    sizes = p.integers("obstacles.polygon_sizes", "vertices of each polygon", minimum=3)
    if len(circles) % 3:
        raise p.error("obstacles.circles", "x, y, radius for each circle", list(circles))
    if 2 * sum(sizes) != len(corners):
        raise p.error("obstacles.polygons", f"x, y of the {sum(sizes)} vertices "
                      "obstacles.polygon_sizes counts", list(corners))
    try:
        found: list[Obstacle] = [CircleObstacle(*circles[i:i + 3])
                                 for i in range(0, len(circles), 3)]
        start = 0
        for size in sizes:
            points = corners[start:start + 2 * size]
            found.append(PolygonObstacle(tuple(zip(points[::2], points[1::2], strict=True))))
            start += 2 * size
    except ValueError as error:
        raise p.error("obstacles", "circles and convex counter-clockwise polygons",
                      str(error)) from error
    return tuple(found)
