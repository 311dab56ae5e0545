"""CDR of ``/diagnostics`` straight from and to :class:`~fwds_sim.wire.status.StatusFields`.

A ``diagnostic_msgs/DiagnosticArray`` is strings of varying length (every value is text), so
it has no fixed layout for :mod:`fwds_sim.wire.cdr`; but it is only strings, counts and one
byte per status, so writing and reading it directly, without building a message object per
status and per key-value pair, is a short walk over the bytes. The bytes are those rosbags
serializes the same message to, and rclpy too but for the alignment padding, which rclpy
leaves uninitialised and this writes as zeros (tested); like rosbags, no padding at the end.

Layout after the 4-byte encapsulation header (CDR little endian): ``header`` (stamp ``int32
sec, uint32 nanosec``, ``frame_id`` string), then a ``uint32`` count of statuses, each
``byte level``, strings ``name``, ``message``, ``hardware_id``, a ``uint32`` count of values,
each a ``key`` and a ``value`` string. A string is a ``uint32`` length counting its NUL
(aligned to 4 from the end of the encapsulation header), the UTF-8 bytes and the NUL.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from functools import cache

from fwds_sim.wire.cdr import ENCAPSULATION
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.status import StatusFields, parse_link_status
from fwds_sim.wire.time import NS_PER_S, stamp_parts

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
