"""Vectorised CDR for the contract's fixed message layouts: a whole topic in one operation.

Every topic the project writes keeps one layout (its frame ids, joint names and sequence
lengths do not change within the topic), so its messages differ only in numbers at fixed byte
offsets. A :class:`Layout` is that message as a template of bytes plus a numpy structured dtype
over the numbers: :func:`pack` writes ``n`` messages from arrays with one assignment per field,
and :func:`unpack` reads ``n`` concatenated payloads with one ``np.frombuffer``, keeping those
whose fixed bytes (encapsulation, strings, counts) match the template. A message that does not
match (another frame id, another joint list, big endian, trailing bytes: a bag from another
tool) is left to the caller's per-message path.

Wire format (OMG CDR as ROS 2 writes it): a 4-byte encapsulation header ``00 01 00 00``
(CDR little endian), then the fields in order, each primitive aligned to its own size counted
from the end of that header; a string is a ``uint32`` length counting its NUL, the bytes and
the NUL; a sequence is a ``uint32`` count and its elements. The whole message is padded to a
multiple of 4 bytes, as Fast DDS sends it and rosbags writes it. :func:`pack` writes padding as
zeros (as rosbags does); :func:`unpack` ignores it (rclpy leaves it uninitialised). Stamps are
``(int32 sec, uint32 nanosec)``; floats ``float64``. No message library is imported.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_kinematics.arrays import BoolArray
from fwds_sim.wire.contract import CLOCK_TYPE, JOINT_STATE_TYPE, ODOMETRY_TYPE

ENCAPSULATION = b"\x00\x01\x00\x00"
"""CDR little endian, no options."""

COVARIANCE = 36
"""Elements of a pose or twist covariance (row-major 6 x 6)."""

Records = np.ndarray[Any, np.dtype[np.void]]
"""One structured record per message, with the :attr:`Layout.dtype` fields."""


@dataclass(frozen=True)
class Layout:
    """One message layout: its bytes with every number zero, and where the numbers are.

    ``template`` holds the whole serialized message (encapsulation header included, padded to a
    multiple of 4) with the numbers and the padding zero; ``dtype`` is a structured dtype of
    ``itemsize == len(template)`` naming each number at its byte offset; ``fixed`` lists the
    byte offsets of the encapsulation, string and count bytes (they must equal the template's
    for a message to be of this layout) and ``padding`` those of the alignment padding, which
    a reader ignores: rclpy's serializer leaves it uninitialised.
    """

    msgtype: str
    template: bytes
    dtype: np.dtype[np.void]
    fixed: np.ndarray[Any, np.dtype[np.intp]]
    padding: np.ndarray[Any, np.dtype[np.intp]]

    @property
    def size(self) -> int:
        """Bytes per message."""
        return len(self.template)


class _Builder:
    """Lays out one message field by field, in CDR order."""

    def __init__(self) -> None:
        self._body = bytearray()
        self._fields: list[tuple[str, str, int, tuple[int, ...]]] = []
        self._padding: list[int] = []

    def _align(self, size: int) -> None:
        pad = -len(self._body) % size
        start = len(ENCAPSULATION) + len(self._body)
        self._padding.extend(range(start, start + pad))
        self._body += bytes(pad)

    def number(self, name: str, fmt: str, count: int = 1) -> None:
        """A primitive (``fmt`` a little-endian numpy code, e.g. ``<f8``) or ``count`` of them."""
        size = np.dtype(fmt).itemsize
        self._align(size)
        offset = len(ENCAPSULATION) + len(self._body)
        self._fields.append((name, fmt, offset, () if count == 1 else (count,)))
        self._body += bytes(size * count)

    def uint32(self, value: int) -> None:
        """A fixed ``uint32`` (a string length or a sequence count)."""
        self._align(4)
        self._body += np.uint32(value).astype("<u4").tobytes()

    def string(self, text: str) -> None:
        """A fixed string: length with its NUL, UTF-8 bytes, NUL."""
        data = text.encode()
        self.uint32(len(data) + 1)
        self._body += data + b"\x00"

    def stamp(self) -> None:
        """A ``builtin_interfaces/Time``: fields ``sec`` and ``nanosec``."""
        self.number("sec", "<i4")
        self.number("nanosec", "<u4")

    def layout(self, msgtype: str) -> Layout:
        self._align(4)
        template = ENCAPSULATION + bytes(self._body)
        dtype = np.dtype({"names": [f[0] for f in self._fields],
                          "formats": [(f[1], f[3]) if f[3] else f[1] for f in self._fields],
                          "offsets": [f[2] for f in self._fields], "itemsize": len(template)})
        free = np.zeros(len(template), dtype=np.bool_)
        for _, fmt, offset, shape in self._fields:
            free[offset:offset + np.dtype(fmt).itemsize * int(np.prod(shape))] = True
        free[self._padding] = True
        return Layout(msgtype, template, dtype, np.flatnonzero(~free),
                      np.array(self._padding, dtype=np.intp))


def clock_layout() -> Layout:
    """``rosgraph_msgs/Clock``: fields ``sec``, ``nanosec``."""
    b = _Builder()
    b.stamp()
    return b.layout(CLOCK_TYPE)


def odometry_layout(frame_id: str, child_frame_id: str) -> Layout:
    """``nav_msgs/Odometry`` with these frames: fields ``sec``, ``nanosec``, ``position``
    (x, y, z; m), ``orientation`` (x, y, z, w), ``pose_covariance`` (36), ``linear`` (x, y,
    z; m/s), ``angular`` (x, y, z; rad/s), ``twist_covariance`` (36)."""
    b = _Builder()
    b.stamp()
    b.string(frame_id)
    b.string(child_frame_id)
    b.number("position", "<f8", 3)
    b.number("orientation", "<f8", 4)
    b.number("pose_covariance", "<f8", COVARIANCE)
    b.number("linear", "<f8", 3)
    b.number("angular", "<f8", 3)
    b.number("twist_covariance", "<f8", COVARIANCE)
    return b.layout(ODOMETRY_TYPE)


def joint_state_layout(frame_id: str, names: Sequence[str], positions: int, velocities: int,
                       efforts: int) -> Layout:
    """``sensor_msgs/JointState`` with this frame, these joint names and these sequence
    lengths: fields ``sec``, ``nanosec`` and, for each non-empty sequence, ``position``
    (rad or m), ``velocity`` (rad/s or m/s), ``effort`` (N m or N), each of shape (length,)."""
    b = _Builder()
    b.stamp()
    b.string(frame_id)
    b.uint32(len(names))
    for name in names:
        b.string(name)
    for field, count in (("position", positions), ("velocity", velocities),
                         ("effort", efforts)):
        b.uint32(count)
        if count:
            b.number(field, "<f8", count)
    return b.layout(JOINT_STATE_TYPE)


class Stencil:
    """One message of ``layout`` written from its numbers or read into them, for a node that
    publishes or takes one at a time (:func:`pack` and :func:`unpack` do a whole topic): the
    stamp and each number of ``slots`` (a field and an element index, in the order
    :meth:`pack` takes and :meth:`unpack` gives the values); writing, the other numbers stay
    zero; reading, a message whose length or fixed bytes differ from the template's is not of
    this layout."""

    def __init__(self, layout: Layout, slots: Sequence[tuple[str, int]]) -> None:
        self._template = layout.template
        fields = layout.dtype.fields
        assert fields is not None  # a structured dtype
        self._stamp = fields["sec"][1]

        def place(name: str, index: int) -> tuple[int, struct.Struct]:
            kind, offset = fields[name][0], fields[name][1]
            element = kind.base if kind.shape else kind
            return offset + index * element.itemsize, struct.Struct("<" + element.char)

        self._slots = [place(name, index) for name, index in slots]
        # Reading: one struct over the stamp and the slots in byte order, skipping the rest.
        by_offset = sorted(range(len(self._slots)), key=lambda i: self._slots[i][0])
        fmt, at = "<", 0
        for offset, number in [(self._stamp, _STAMP),
                               *(self._slots[i] for i in by_offset)]:
            fmt += f"{offset - at}x{number.format.lstrip('<')}"
            at = offset + number.size
        self._reader = struct.Struct(fmt)
        self._order = [by_offset.index(i) for i in range(len(self._slots))]
        runs = np.split(layout.fixed, np.flatnonzero(np.diff(layout.fixed) != 1) + 1)
        self._fixed = [(int(run[0]), int(run[-1]) + 1) for run in runs if run.size]

    def pack(self, stamp_ns: int, values: Sequence[float]) -> bytes:
        """The message stamped ``stamp_ns`` (floor division, as :func:`stamp_fields`)."""
        message = bytearray(self._template)
        _STAMP.pack_into(message, self._stamp, *divmod(stamp_ns, 1_000_000_000))
        for (offset, number), value in zip(self._slots, values, strict=True):
            number.pack_into(message, offset, value)
        return bytes(message)

    def unpack(self, message: bytes) -> tuple[int, list[float]] | None:
        """The stamp (ns) and the slots' numbers of a message of this layout; None for a
        message of another layout (for the per-message path)."""
        template = self._template
        if len(message) != len(template) or any(
                message[start:end] != template[start:end] for start, end in self._fixed):
            return None
        sec, nanosec, *numbers = self._reader.unpack(message[:self._reader.size])
        return sec * 1_000_000_000 + nanosec, [numbers[i] for i in self._order]


_STAMP = struct.Struct("<iI")


def stamps(recs: Records) -> np.ndarray[Any, np.dtype[np.int64]]:
    """Every record's stamp (ns) from its ``sec``/``nanosec``."""
    return recs["sec"].astype(np.int64) * 1_000_000_000 + recs["nanosec"].astype(np.int64)


def exactly(function: Callable[..., float], *columns: np.ndarray[Any, Any]
            ) -> np.ndarray[Any, np.dtype[np.float64]]:
    """``function`` (a ``math`` one) of each element of ``columns`` (of each tuple of their
    elements): the floats a per-message writer or reader computes, where numpy's own SIMD
    functions may round the last bit otherwise."""
    return np.fromiter(map(function, *(column.tolist() for column in columns)),
                       dtype=np.float64, count=len(columns[0]))


def records(layout: Layout, count: int) -> Records:
    """``count`` messages of ``layout`` with every number zero, to fill field by field."""
    blob = np.frombuffer(layout.template * count, dtype=np.uint8).copy()
    return blob.view(layout.dtype)


def pack(recs: Records) -> list[bytes]:
    """Each record's serialized message (filled from :func:`records`)."""
    blob, size = recs.tobytes(), recs.dtype.itemsize
    return [blob[i:i + size] for i in range(0, len(blob), size)]


def stamp_fields(recs: Records, stamps_ns: np.ndarray[Any, np.dtype[np.int64]]) -> None:
    """Set every record's ``sec``/``nanosec`` from integer nanoseconds (floor division, as
    :func:`fwds_sim.wire.time.stamp_parts`)."""
    sec, nanosec = np.divmod(stamps_ns, 1_000_000_000)
    recs["sec"] = sec
    recs["nanosec"] = nanosec


def unpack(layout: Layout, payloads: Sequence[bytes]) -> tuple[Records, BoolArray]:
    """The payloads of ``layout``, decoded at once: the records of those that match it, in
    order, and which payloads matched (the others are for the per-message path)."""
    size = layout.size
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
    sized = lengths == size
    blob = b"".join(payloads) if sized.all() else b"".join(
        p for p, ok in zip(payloads, sized.tolist(), strict=True) if ok)
    rows = np.frombuffer(blob, dtype=np.uint8).reshape(-1, size)
    template = np.frombuffer(layout.template, dtype=np.uint8)
    same = (rows[:, layout.fixed] == template[layout.fixed]).all(axis=1)
    matched = sized.copy()
    matched[sized] = same
    return rows[same].reshape(-1).view(layout.dtype), matched
