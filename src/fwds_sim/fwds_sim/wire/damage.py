"""A corrupted ``sensor_msgs/JointState`` (the leader's posture on an imperfect link,
:class:`fwds_kinematics.link.CorruptionKind`): its CDR bytes damaged so that the receiver's own
validation (:func:`fwds_sim.wire.leader_posture.parse_leader_posture`) refuses it, every time.

- ``nan``: one of its positions or velocities becomes NaN: refused as not finite.
- ``bits``: one of the five low bits of one character of a joint name flips: the name stays
  printable ASCII (the message still deserializes) but is no longer the one the contract
  expects, and the contract's names differ from each other, so one expected joint is missing.

CDR carries no checksum: a flip inside a number would pass for another value, which is why
the damage is placed where a receiver can tell. Which value, character and bit come from
``seed`` (SplitMix64 draws, the same on every machine).
"""

from __future__ import annotations

import struct

from fwds_kinematics.link import CorruptionKind, draws
from fwds_sim.wire.cdr import ENCAPSULATION

_U32 = struct.Struct("<I")
_NAN = struct.pack("<d", float("nan"))


def _string_at(raw: bytes, at: int) -> tuple[int, int, int]:
    """The string whose length is at the 4-aligned offset at or after ``at``: (first char,
    end without the NUL, offset after it)."""
    at += -(at - len(ENCAPSULATION)) % 4
    (size,) = _U32.unpack_from(raw, at)
    return at + 4, at + 3 + size, at + 4 + size


def _floats_at(raw: bytes, at: int) -> tuple[list[int], int]:
    """The offsets of a float64 sequence's elements whose count is at or after ``at``, and
    the offset after it."""
    at += -(at - len(ENCAPSULATION)) % 4
    (count,) = _U32.unpack_from(raw, at)
    at += 4
    if count:
        at += -(at - len(ENCAPSULATION)) % 8
    return [at + 8 * i for i in range(count)], at + 8 * count


def _layout(raw: bytes) -> tuple[list[tuple[int, int]], list[int]]:
    """A little-endian JointState's joint-name character spans and position and velocity
    offsets."""
    if raw[:len(ENCAPSULATION)] != ENCAPSULATION:
        msg = "not a little-endian CDR message"
        raise ValueError(msg)
    _, _, at = _string_at(raw, len(ENCAPSULATION) + 8)  # header: stamp, then frame_id
    at += -(at - len(ENCAPSULATION)) % 4
    (names,) = _U32.unpack_from(raw, at)
    at += 4
    spans = []
    for _ in range(names):
        first, end, at = _string_at(raw, at)
        spans.append((first, end))
    positions, at = _floats_at(raw, at)
    velocities, _ = _floats_at(raw, at)
    return spans, positions + velocities


def damage(raw: bytes, kind: CorruptionKind, seed: int) -> bytes:
    """``raw`` (a JointState's CDR bytes) damaged as ``kind`` says, chosen by ``seed``.
    ``ValueError`` if it is not one with joint names and values to damage."""
    spans, values = _layout(raw)
    pick, char, bit = draws(seed, 0, 0, 3)
    out = bytearray(raw)
    if kind is CorruptionKind.NAN:
        if not values:
            msg = "no position or velocity to set to NaN"
            raise ValueError(msg)
        at = values[pick % len(values)]
        out[at:at + 8] = _NAN
    else:
        named = [span for span in spans if span[1] > span[0]]
        if not named:
            msg = "no joint name to damage"
            raise ValueError(msg)
        first, end = named[pick % len(named)]
        out[first + char % (end - first)] ^= 1 << (bit % 5)
    return bytes(out)
