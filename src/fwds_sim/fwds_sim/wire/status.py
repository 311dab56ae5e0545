"""The nodes' statuses on ``/diagnostics``: typed records, their key-value form, and back.

A record (:class:`ControllerStatus`, :class:`CarStatus`, :class:`DriverStatus`) becomes
:class:`StatusFields` (level, name, message, hardware id, key-value pairs; keys from
:mod:`fwds_sim.wire.contract`), which :func:`diagnostic_status_message` turns into a
``DiagnosticStatus`` over a message kit and
:func:`diagnostic_array_cdr` into its bytes; the parsers read :class:`StatusFields` (from
those bytes, or from a message of either library by :func:`fields_of`) back into the record,
so the nodes and the bag analysis decode statuses one way. A controller's numbers at the
control rate go on its state topic (:mod:`fwds_sim.wire.controller_state`); its status here
is its health, sent when :class:`HealthThrottle` says.

The bytes: a ``diagnostic_msgs/DiagnosticArray`` is strings of varying length (every value is
text), so it has no fixed layout for :mod:`fwds_sim.wire.cdr`; but it is only strings, counts
and one byte per status, so writing and reading it directly, without building a message object
per status and per key-value pair, is a short walk over the bytes. The bytes are those rosbags
serializes the same message to, and rclpy too but for the alignment padding, which rclpy
leaves uninitialised and this writes as zeros (tested); like rosbags, no padding at the end.

Layout after the 4-byte encapsulation header (CDR little endian): ``header`` (stamp ``int32
sec, uint32 nanosec``, ``frame_id`` string), then a ``uint32`` count of statuses, each
``byte level``, strings ``name``, ``message``, ``hardware_id``, a ``uint32`` count of values,
each a ``key`` and a ``value`` string. A string is a ``uint32`` length counting its NUL
(aligned to 4 from the end of the encapsulation header), the UTF-8 bytes and the NUL.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any

from fwds_kinematics.follower import FollowerMemory, FollowerReport
from fwds_kinematics.state import Posture
from fwds_sim.wire.cdr import ENCAPSULATION
from fwds_sim.wire.contract import (
    DIAGNOSTIC_ARRAY_TYPE,
    CarKey,
    ControllerKey,
    DriverKey,
    LinkKey,
    Mode,
    car_status_name,
    controller_status_name,
    driver_status_name,
)
from fwds_sim.wire.errors import BadMessageError, Rejections, RejectReason, reason_key
from fwds_sim.wire.kit import MessageKit, header_message
from fwds_sim.wire.origin import Conflict, conflict_values, parse_conflicts
from fwds_sim.wire.time import NS_PER_S, stamp_parts

OK, WARN, ERROR = 0, 1, 2
"""``diagnostic_msgs/DiagnosticStatus`` levels."""

DiagnosticStatus = Any
"""A ``diagnostic_msgs/DiagnosticStatus`` of either message library, read by field name."""


def _flag(value: bool) -> str:
    return "true" if value else "false"


def _parse_flag(value: str) -> bool:
    if value not in ("true", "false"):
        raise BadMessageError(RejectReason.MALFORMED, f"flag {value!r} is neither true nor false")
    return value == "true"


_REASON_KEYS = tuple((reason, reason_key(reason)) for reason in RejectReason)
"""Each reason with its key, formatted once (a bag holds a status per follower and sample)."""


def _rejection_values(total_key: str, rejected: Rejections) -> list[tuple[str, str]]:
    """The total, then one key per reason seen, in the reasons' order (absent reasons have no
    key, so a clean run's status has exactly the contract's keys)."""
    if not rejected:
        return [(total_key, "0")]
    return [(total_key, str(sum(rejected.values())))] + [
        (key, str(n)) for r, key in _REASON_KEYS if (n := rejected.get(r, 0))]


def _parse_rejections(values: Mapping[str, str]) -> dict[RejectReason, int]:
    return {r: int(values[key]) for r, key in _REASON_KEYS if key in values}


def _parse_conflicts(values: Mapping[str, str]) -> tuple[Conflict, ...]:
    try:
        return parse_conflicts(values)
    except ValueError as error:
        raise BadMessageError(RejectReason.MALFORMED, f"conflict: {error}") from None


@dataclass(frozen=True)
class StatusFields:
    """A ``diagnostic_msgs/DiagnosticStatus`` as plain values (:func:`diagnostic_status_message`
builds the message)."""

    level: int
    name: str
    message: str
    hardware_id: str
    values: Sequence[tuple[str, str]]


def fields_of(status: DiagnosticStatus) -> StatusFields:
    """A ``DiagnosticStatus`` message of either library as plain fields (rclpy gives the
    ``byte`` level as one byte of ``bytes``, rosbags as an int)."""
    level = status.level
    return StatusFields(level[0] if isinstance(level, bytes) else int(level), status.name,
                        status.message, status.hardware_id,
                        [(kv.key, kv.value) for kv in status.values])


def _values(status: StatusFields) -> dict[str, str]:
    return dict(status.values)


def _lookup(values: Mapping[str, str], key: str) -> str:
    try:
        return values[key]
    except KeyError:
        raise BadMessageError(RejectReason.MALFORMED, f"status lacks key {key!r}") from None


@dataclass(frozen=True)
class ControllerStatus:
    """A follower controller's status (``fwds/<robot>/controller``), one control sample.

    Errors in m and rad (heading error wrapped), the reference posture, the follower's own
    posture the sample answers (``state``; the driver's markers show it), the mode
    (:class:`fwds_sim.wire.contract.Mode`), the frame switches so far, whether a limit cut the
    command (in the controller or, with the same limits and step, in the car), the law's
    guard, blow-up and infeasibility flags, the latched divergence, the rejected inputs, and
    the age (s) of the newest leader posture taken (nan before the first), the conflicts
    on its guarded inputs (:mod:`fwds_sim.wire.origin`), and what the formation operations
    set: the slot (distance m, bearing rad) of the sample, the law and the robot followed;
    and the mpc law's solve time (s, nan for the other laws) and fallbacks so far.
    """

    robot: str
    position_error: float
    heading_error: float
    reference: Posture
    state: Posture
    mode: str
    frame_switches: int
    saturated: bool
    guarded: bool
    blown_up: bool
    infeasible: bool
    diverged: bool
    rejected: Rejections = field(default_factory=dict)
    posture_age: float = math.nan
    conflicts: tuple[Conflict, ...] = ()
    slot: tuple[float, float] = (math.nan, math.nan)
    law: str = ""
    follows: str = ""
    yields_to: str = ""
    solve_time: float = math.nan
    fallbacks: int = 0

    @staticmethod
    def of(robot: str, report: FollowerReport, memory: FollowerMemory, state: Posture,
           mode: str, saturated: bool, rejected: Rejections,
           posture_age: float, conflicts: tuple[Conflict, ...] = (),
           settings: tuple[tuple[float, float], str, str] = ((math.nan, math.nan), "", "")
           ) -> ControllerStatus:
        """From one :func:`fwds_kinematics.follower.control` step (scalar fields) answering
        the follower's ``state``; ``settings`` the slot, law and robot followed."""
        return ControllerStatus(
            robot, float(report.position_error), float(report.heading_error), report.reference,
            state, mode, int(memory.frame_switches), saturated, bool(report.guarded),
            bool(report.blown_up), bool(report.infeasible), bool(memory.diverged),
            dict(rejected), posture_age, conflicts, *settings,
            solve_time=float(report.solve_time), fallbacks=memory.plan.fallbacks)


def controller_level(status: ControllerStatus) -> int:
    """ERROR once diverged; WARN while a limit, guard, blow-up, infeasible target or
    conflict shows, or the mode is not tracking; OK otherwise."""
    warn = (status.saturated or status.guarded or status.infeasible or status.blown_up
            or status.mode != Mode.TRACKING or bool(status.conflicts))
    return ERROR if status.diverged else WARN if warn else OK


def controller_health(status: ControllerStatus) -> Hashable:
    """What a change of sends a controller's status at once (:class:`HealthThrottle`): its
    level, mode, rejections and conflicts."""
    return (controller_level(status), status.mode, frozenset(status.rejected.items()),
            status.conflicts)


HEALTH_PERIOD_NS = 100_000_000
"""A status on ``/diagnostics`` at most this often (ns of its stamps: 10 Hz), but at once on
a change of its health."""


class HealthThrottle:
    """When a node's next status is due on ``/diagnostics``: the first, each one whose health
    (any hashable summary) differs from the last sent, and one at least
    :data:`HEALTH_PERIOD_NS` after the last sent, by stamp (so a lockstep node and the batch
    bag writer send the same ones)."""

    def __init__(self) -> None:
        self._last: tuple[int, Hashable] | None = None

    def due(self, stamp_ns: int, health: Hashable) -> bool:
        """Whether to send the status stamped ``stamp_ns`` (if so, it counts as sent)."""
        last = self._last
        if last is None or health != last[1] or stamp_ns - last[0] >= HEALTH_PERIOD_NS:
            self._last = (stamp_ns, health)
            return True
        return False


def controller_fields(status: ControllerStatus) -> StatusFields:
    """The status at :func:`controller_level`; the message is the mode."""
    ref, state = status.reference, status.state
    level = controller_level(status)
    k = ControllerKey
    values = [
        (k.POSITION_ERROR, repr(status.position_error)),
        (k.HEADING_ERROR, repr(status.heading_error)),
        (k.REFERENCE_X, repr(float(ref.x))),
        (k.REFERENCE_Y, repr(float(ref.y))),
        (k.REFERENCE_THETA, repr(float(ref.theta))),
        (k.REFERENCE_PHI, repr(float(ref.phi))),
        (k.STATE_X, repr(float(state.x))),
        (k.STATE_Y, repr(float(state.y))),
        (k.STATE_THETA, repr(float(state.theta))),
        (k.STATE_PHI, repr(float(state.phi))),
        (k.MODE, status.mode),
        (k.FRAME_SWITCHES, str(status.frame_switches)),
        (k.SATURATED, _flag(status.saturated)),
        (k.GUARDED, _flag(status.guarded)),
        (k.BLOWN_UP, _flag(status.blown_up)),
        (k.INFEASIBLE, _flag(status.infeasible)),
        (k.DIVERGED, _flag(status.diverged)),
        (k.POSTURE_AGE, repr(float(status.posture_age))),
        *_rejection_values(k.REJECTED, status.rejected),
        *conflict_values(status.conflicts),
        (k.SLOT_DISTANCE, repr(float(status.slot[0]))),
        (k.SLOT_BEARING, repr(float(status.slot[1]))),
        (k.LAW, status.law),
        (k.FOLLOWS, status.follows),
        (k.YIELDS_TO, status.yields_to),
        (k.SOLVE_TIME, repr(float(status.solve_time))),
        (k.FALLBACKS, str(status.fallbacks)),
    ]
    return StatusFields(level, controller_status_name(status.robot), status.mode, status.robot,
                   values)


@dataclass(frozen=True)
class CarStatus:
    """A simulated car's status (``fwds/<robot>/car``): jammed now, jams so far (rising
    edges), whether a limit cut its last command, whether it stopped because its command is
    older than its timeout (realtime), the commands it rejected, the conflicts on its
    command topic and the states it has published (None: a recording made before it said)."""

    robot: str
    jammed: bool
    jam_events: int
    saturated: bool
    timed_out: bool = False
    rejected: Rejections = field(default_factory=dict)
    conflicts: tuple[Conflict, ...] = ()
    states_published: int | None = None


def car_fields(status: CarStatus) -> StatusFields:
    """WARN when timed out, jammed, saturated or in conflict (the message says which), OK
    otherwise."""
    message = ("command timeout: stopped" if status.timed_out else "jammed" if status.jammed
               else "saturated" if status.saturated
               else "publisher conflict" if status.conflicts else "ok")
    level = OK if message == "ok" else WARN
    return StatusFields(level, car_status_name(status.robot), message, status.robot, [
        (CarKey.JAMMED, _flag(status.jammed)),
        (CarKey.JAM_EVENTS, str(status.jam_events)),
        (CarKey.SATURATED, _flag(status.saturated)),
        *_rejection_values(CarKey.REJECTED, status.rejected),
        *conflict_values(status.conflicts),
        *(() if status.states_published is None
          else ((CarKey.STATES_PUBLISHED, str(status.states_published)),)),
    ])


def parse_car_status(status: StatusFields) -> CarStatus:
    """Read a car status back."""
    values = _values(status)
    try:
        return CarStatus(status.hardware_id, _parse_flag(_lookup(values, CarKey.JAMMED)),
                         int(_lookup(values, CarKey.JAM_EVENTS)),
                         _parse_flag(_lookup(values, CarKey.SATURATED)),
                         status.message.startswith("command timeout"),
                         _parse_rejections(values), _parse_conflicts(values),
                         None if (published := values.get(CarKey.STATES_PUBLISHED)) is None
                         else int(published))
    except ValueError as error:
        raise BadMessageError(RejectReason.MALFORMED, str(error)) from None


@dataclass(frozen=True)
class DriverStatus:
    """The leader driver's status (``fwds/<leader>/driver``): whether a limit cut its last
    command, whether the leader is jammed, the inputs it rejected and the conflicts on its
    guarded inputs (``/clock``)."""

    robot: str
    saturated: bool
    jammed: bool
    rejected: Rejections = field(default_factory=dict)
    conflicts: tuple[Conflict, ...] = ()


def driver_fields(status: DriverStatus) -> StatusFields:
    """WARN when jammed, saturated or in conflict, OK otherwise."""
    message = ("jammed" if status.jammed else "saturated" if status.saturated
               else "publisher conflict" if status.conflicts else "ok")
    level = OK if message == "ok" else WARN
    return StatusFields(level, driver_status_name(status.robot), message, status.robot, [
        (DriverKey.SATURATED, _flag(status.saturated)),
        (DriverKey.JAMMED, _flag(status.jammed)),
        *_rejection_values(DriverKey.REJECTED, status.rejected),
        *conflict_values(status.conflicts),
    ])


@dataclass(frozen=True)
class LinkStatus:
    """A posture link node's status (``fwds/<follower>/link``) after one leader posture: the
    copies it delivered on handling it, its counts of messages so far by what became of them
    (:class:`fwds_kinematics.link.Fate`, and duplicated, held back, corrupted), the copies
    still in flight, the upstream messages it rejected and the conflicts on its input."""

    robot: str
    delivered_now: int
    sent: int
    delivered: int
    lost: int
    outage: int
    duplicated: int
    held_back: int
    corrupted: int
    in_flight: int
    rejected: Rejections = field(default_factory=dict)
    conflicts: tuple[Conflict, ...] = ()


_LINK_COUNTS = ((LinkKey.DELIVERED_NOW, "delivered_now"), (LinkKey.SENT, "sent"),
                (LinkKey.DELIVERED, "delivered"), (LinkKey.LOST, "lost"),
                (LinkKey.OUTAGE, "outage"), (LinkKey.DUPLICATED, "duplicated"),
                (LinkKey.HELD_BACK, "held_back"), (LinkKey.CORRUPTED, "corrupted"),
                (LinkKey.IN_FLIGHT, "in_flight"))
"""Each count of a link status with its key."""


def link_fields(status: LinkStatus, name: str) -> StatusFields:
    """A link's status called ``name`` (:func:`link_status_name` or
    :func:`command_link_status_name` of the follower): WARN once the link has lost, damaged
    or rejected anything, OK otherwise; the message says how many of the messages sent
    arrived."""
    impaired = (status.lost or status.outage or status.corrupted or status.rejected
                or status.conflicts)
    values = [(key, str(getattr(status, name))) for key, name in _LINK_COUNTS]
    return StatusFields(WARN if impaired else OK, name,
                        f"{status.delivered} of {status.sent} delivered", status.robot,
                        [*values, *_rejection_values(LinkKey.REJECTED, status.rejected),
                         *conflict_values(status.conflicts)])


def parse_link_status(status: StatusFields) -> LinkStatus:
    """Read a link status back (raises :class:`BadMessageError` on a missing or bad value)."""
    values = _values(status)
    try:
        counts = {name: int(_lookup(values, key)) for key, name in _LINK_COUNTS}
    except ValueError as error:
        raise BadMessageError(RejectReason.MALFORMED, str(error)) from None
    return LinkStatus(status.hardware_id, **counts, rejected=_parse_rejections(values),
                      conflicts=_parse_conflicts(values))


# --- the message's bytes -------------------------------------------------------------------

_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_PAD = (b"", b"\x00\x00\x00", b"\x00\x00", b"\x00")
"""Zeros that bring a length ``n`` to a multiple of 4, by ``n % 4``."""


@cache
def _fixed_string(text: str) -> bytes:
    """A string that recurs (a name, a key, a flag) as CDR: length with its NUL, bytes, NUL."""
    data = text.encode()
    return _U32.pack(len(data) + 1) + data + b"\x00"


@cache
def _key_then_aligned(key: str, misalignment: int) -> bytes:
    """A key at an offset ``misalignment`` (0-3) past a multiple of 4: the zeros that align it,
    the key as a string, and the zeros that align its value after it."""
    string = _fixed_string(key)
    return _PAD[misalignment] + string + _PAD[len(string) & 3]


def diagnostic_array_cdr(stamp_ns: int, statuses: Sequence[StatusFields]) -> bytes:
    """The CDR of one ``/diagnostics`` message stamped ``stamp_ns`` (ns), empty frame id."""
    # Inlined, since the batch bag writes one per follower and sample: the frame id is the
    # empty string; every string and count is aligned to 4 first.
    out = bytearray(ENCAPSULATION)
    out += _STAMP.pack(*stamp_parts(stamp_ns))
    out += _fixed_string("")
    out += _PAD[len(out) & 3]
    out += _U32.pack(len(statuses))
    for status in statuses:
        out.append(status.level)
        out += _PAD[len(out) & 3]
        out += _fixed_string(status.name)
        for text in (status.message, status.hardware_id):
            out += _PAD[len(out) & 3]
            out += _fixed_string(text)
        out += _PAD[len(out) & 3]
        out += _U32.pack(len(status.values))
        for key, value in status.values:
            out += _key_then_aligned(key, len(out) & 3)
            data = value.encode()
            out += _U32.pack(len(data) + 1)
            out += data
            out.append(0)
    return bytes(out)


def _strings(raw: bytes, at: int, count: int) -> tuple[list[str], int]:
    """``count`` consecutive strings from offset ``at``, and the offset after them."""
    unpack, texts = _U32.unpack_from, []
    for _ in range(count):
        at += -at & 3
        (size,) = unpack(raw, at)
        end = at + 3 + size
        if size == 0 or raw[end] != 0:
            msg = f"string of {size} bytes at offset {at} does not end in NUL"
            raise ValueError(msg)
        texts.append(raw[at + 4:end].decode())
        at = end + 1
    return texts, at


def _count(raw: bytes, at: int) -> tuple[int, int]:
    at += -at & 3
    return _U32.unpack_from(raw, at)[0], at + 4


def parse_diagnostic_array(raw: bytes) -> tuple[int, list[StatusFields]]:
    """One ``/diagnostics`` payload's stamp (ns) and statuses; :class:`BadMessageError`
    (malformed) if it is not a little-endian ``DiagnosticArray`` or is cut short."""
    if raw[:len(ENCAPSULATION)] != ENCAPSULATION:
        raise BadMessageError(RejectReason.MALFORMED,
                              f"encapsulation {bytes(raw[:4]).hex()} is not CDR little endian")
    try:
        sec, nanosec = _STAMP.unpack_from(raw, len(ENCAPSULATION))
        _, at = _strings(raw, len(ENCAPSULATION) + _STAMP.size, 1)  # frame_id: unused
        count, at = _count(raw, at)
        statuses = []
        for _ in range(count):
            level = raw[at]
            (name, message, hardware_id), at = _strings(raw, at + 1, 3)
            pairs, at = _count(raw, at)
            texts, at = _strings(raw, at, 2 * pairs)
            statuses.append(StatusFields(level, name, message, hardware_id,
                                         list(zip(texts[::2], texts[1::2], strict=True))))
    except (struct.error, IndexError, ValueError) as error:
        raise BadMessageError(RejectReason.MALFORMED,
                              f"damaged DiagnosticArray: {error}") from None
    if len(raw) - at > 3:
        raise BadMessageError(RejectReason.MALFORMED,
                              f"{len(raw) - at} bytes after the DiagnosticArray")
    return sec * NS_PER_S + nanosec, statuses


def link_step(raw: bytes, name: str) -> tuple[int, int]:
    """A link node's status (the CDR bytes of its DiagnosticArray): its stamp (ns) and how
    many copies the status called ``name`` says the link delivered at it."""
    stamp_ns, statuses = parse_diagnostic_array(raw)
    for status in statuses:
        if status.name == name:
            return stamp_ns, parse_link_status(status).delivered_now
    raise BadMessageError(RejectReason.MALFORMED, f"no status {name!r} in the link's status")


def diagnostic_status_message(kit: MessageKit, fields: StatusFields) -> Any:
    """``diagnostic_msgs/DiagnosticStatus`` of plain status fields, built with ``kit``."""
    return kit.make("diagnostic_msgs/msg/DiagnosticStatus", level=fields.level,
                    name=fields.name, message=fields.message, hardware_id=fields.hardware_id,
                    values=[kit.make("diagnostic_msgs/msg/KeyValue", key=k, value=v)
                            for k, v in fields.values])


def diagnostic_array_message(kit: MessageKit, stamp_ns: int, statuses: Sequence[Any]) -> Any:
    """One ``/diagnostics`` message of ``statuses`` (``DiagnosticStatus`` messages of the
    same kit)."""
    return kit.make(DIAGNOSTIC_ARRAY_TYPE, header=header_message(kit, stamp_ns),
                    status=list(statuses))


def controller_status_cdr(stamp_ns: int, status: ControllerStatus) -> bytes:
    """``/diagnostics`` with one controller status, serialized."""
    return diagnostic_array_cdr(stamp_ns, [controller_fields(status)])


def car_status_cdr(stamp_ns: int, status: CarStatus) -> bytes:
    """``/diagnostics`` with one car status, serialized."""
    return diagnostic_array_cdr(stamp_ns, [car_fields(status)])


def driver_status_cdr(stamp_ns: int, status: DriverStatus) -> bytes:
    """``/diagnostics`` with the driver's status, serialized."""
    return diagnostic_array_cdr(stamp_ns, [driver_fields(status)])
