"""Times on the wire: a stamp is an integer number of nanoseconds.

Sim time ``t_k = k dt`` (s) becomes ``round(t_k * 1e9)`` ns (:func:`nanoseconds`), so every
node computes the same stamp for step ``k`` and stamps are compared as integers, never as
floats. ``builtin_interfaces/Time`` objects are read duck-typed (``sec``, ``nanosec``): rclpy's
and rosbags' alike.
"""

from __future__ import annotations

import struct
from typing import Protocol

from fwds_sim.wire.contract import MARKER_ARRAY_TYPE, STAMP_OFFSET

NS_PER_S = 1_000_000_000
"""Nanoseconds per second."""


class Stamp(Protocol):
    """A ``builtin_interfaces/Time`` of either message library."""

    sec: int
    nanosec: int


def nanoseconds(t: float) -> int:
    """Seconds to the integer nanoseconds of a stamp: ``round(t * 1e9)``."""
    return round(t * 1e9)


def stamp_parts(stamp_ns: int) -> tuple[int, int]:
    """Integer nanoseconds to ``(sec, nanosec)`` of a ``builtin_interfaces/Time``."""
    return stamp_ns // NS_PER_S, stamp_ns % NS_PER_S


def from_time(stamp: Stamp) -> int:
    """``builtin_interfaces/Time`` to integer nanoseconds (exact)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def _stamp_at(raw: bytes, offset: int) -> int:
    endian = "<" if raw[1] == 1 else ">"  # encapsulation kind: 0x0001 CDR_LE, 0x0000 CDR_BE
    sec, nanosec = struct.unpack_from(f"{endian}iI", raw, offset)
    return int(sec) * NS_PER_S + int(nanosec)


def header_stamp_ns(raw: bytes) -> int:
    """The stamp (ns) of a serialized message that starts with a ``std_msgs/Header`` (its CDR
    bytes, as a raw subscription delivers them), read without deserializing the message."""
    return _stamp_at(raw, 4)  # after the 4-byte encapsulation header


def first_stamp_ns(raw: bytes, msgtype: str) -> int | None:
    """The stamp (ns) a serialized message of ``msgtype`` carries first (its header's, the
    clock's, or its first marker's), or None if it has none."""
    if msgtype == MARKER_ARRAY_TYPE:
        endian = "<" if raw[1] == 1 else ">"
        (count,) = struct.unpack_from(f"{endian}I", raw, 4)
        return _stamp_at(raw, 8) if count else None
    offset = STAMP_OFFSET.get(msgtype)
    return None if offset is None else _stamp_at(raw, offset)
