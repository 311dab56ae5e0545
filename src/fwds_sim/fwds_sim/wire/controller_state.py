"""``/<follower>/controller_state``: a follower controller's numbers at the control rate.

A ``sensor_msgs/JointState`` with fixed names, one per quantity (:data:`STATE_NAMES`, the
keys of :class:`fwds_sim.wire.contract.ControllerKey`, units in the name), each value in
``position``; no velocities nor efforts; frame ``world`` (the postures are in it); stamped as
the command it goes with. The mpc law's solve time and fallbacks come last (nan and 0 for
the other laws). PlotJuggler plots each by its name, Foxglove as ``.position[i]`` in
the order of :data:`STATE_NAMES`. The mode is its index in
:data:`fwds_sim.wire.contract.MODES`, a flag 0 or 1, ``rejected_messages`` the total so far
(``/diagnostics`` says by what reason, at most 10 Hz: :mod:`fwds_sim.wire.status`).

This module is the message's one home: its layout, its bytes from a
:class:`~fwds_sim.wire.status.ControllerStatus` (one message, for a node; a whole topic, for
the batch bag writer), its record read back from one message, and a whole topic read back
at once (for the bag analysis).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np

from fwds_kinematics.arrays import BoolArray, FloatArray, IntArray
from fwds_kinematics.state import Posture
from fwds_sim.wire import cdr
from fwds_sim.wire.contract import MODES, WORLD_FRAME, ControllerKey
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.status import ControllerStatus

_K = ControllerKey
STATE_NAMES = (_K.POSITION_ERROR, _K.HEADING_ERROR, _K.REFERENCE_X, _K.REFERENCE_Y,
               _K.REFERENCE_THETA, _K.REFERENCE_PHI, _K.STATE_X, _K.STATE_Y, _K.STATE_THETA,
               _K.STATE_PHI, _K.MODE, _K.FRAME_SWITCHES, _K.SATURATED, _K.GUARDED,
               _K.BLOWN_UP, _K.INFEASIBLE, _K.DIVERGED, _K.POSTURE_AGE, _K.REJECTED,
               _K.SOLVE_TIME, _K.FALLBACKS)
"""The message's joint names, in the order of its values."""

INDEX = {name: i for i, name in enumerate(STATE_NAMES)}
"""Each name's index in ``position``."""

_FLAGS = (_K.SATURATED, _K.GUARDED, _K.BLOWN_UP, _K.INFEASIBLE, _K.DIVERGED)
_COUNTS = (_K.MODE, _K.FRAME_SWITCHES, _K.REJECTED, _K.FALLBACKS)


@cache
def state_layout() -> cdr.Layout:
    """The topic's one layout: frame ``world``, :data:`STATE_NAMES`, positions only."""
    return cdr.joint_state_layout(WORLD_FRAME, STATE_NAMES, len(STATE_NAMES), 0, 0)


@cache
def _stencil() -> cdr.Stencil:
    return cdr.Stencil(state_layout(), [("position", i) for i in range(len(STATE_NAMES))])


def mode_code(mode: str) -> int:
    """The code of ``mode`` (:data:`fwds_sim.wire.contract.MODES`)."""
    return MODES.index(mode)


def state_values(status: ControllerStatus) -> list[float]:
    """A status's numbers in the order of :data:`STATE_NAMES`."""
    ref, own = status.reference, status.state
    return [status.position_error, status.heading_error, float(ref.x), float(ref.y),
            float(ref.theta), float(ref.phi), float(own.x), float(own.y), float(own.theta),
            float(own.phi), mode_code(status.mode), status.frame_switches,
            status.saturated, status.guarded, status.blown_up, status.infeasible,
            status.diverged, status.posture_age, sum(status.rejected.values()),
            status.solve_time, status.fallbacks]


def controller_state_cdr(stamp_ns: int, status: ControllerStatus) -> bytes:
    """One message stamped ``stamp_ns``, serialized."""
    return _stencil().pack(stamp_ns, state_values(status))


def controller_state_payloads(stamps_ns: IntArray, values: FloatArray) -> list[bytes]:
    """A whole topic: one message per stamp, ``values`` of shape (n, len(STATE_NAMES))."""
    recs = cdr.records(state_layout(), len(stamps_ns))
    cdr.stamp_fields(recs, stamps_ns)
    recs["position"] = values
    return cdr.pack(recs)


@dataclass(frozen=True)
class ControllerState:
    """One message read back: its stamp (ns) and numbers (units as in :data:`STATE_NAMES`)."""

    stamp_ns: int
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
    posture_age: float
    rejected: int
    solve_time: float
    fallbacks: int


def _refuse_bad(values: FloatArray) -> None:
    """A :class:`BadMessageError` if a mode, count or flag of ``values`` (n, names) is not
    one: a code of :data:`MODES`, a whole number >= 0, 0 or 1."""
    for name in (*_COUNTS, *_FLAGS):
        column = values[:, INDEX[name]]
        top = len(MODES) - 1 if name == _K.MODE else 1 if name in _FLAGS else math.inf
        bad = ~((column >= 0) & (column <= top) & (np.floor(column) == column))
        if bad.any():
            raise BadMessageError(RejectReason.MALFORMED,
                                  f"{name} {column[bad][0]!r} is not a whole number in "
                                  f"[0, {top:g}]")


def state_of(stamp_ns: int, values: Sequence[float]) -> ControllerState:
    """The record of one message's stamp (ns) and values (a :class:`BadMessageError` for a
    bad code)."""
    _refuse_bad(np.array([values], dtype=np.float64))
    v = [float(value) for value in values]

    def posture(first: str) -> Posture:  # x, y, theta, phi follow each other
        at = INDEX[first]
        return Posture(*(np.asarray(x) for x in v[at:at + 4]))

    def flag(name: str) -> bool:
        return v[INDEX[name]] == 1.0

    return ControllerState(
        stamp_ns, v[INDEX[_K.POSITION_ERROR]], v[INDEX[_K.HEADING_ERROR]],
        posture(_K.REFERENCE_X), posture(_K.STATE_X), MODES[int(v[INDEX[_K.MODE]])],
        int(v[INDEX[_K.FRAME_SWITCHES]]), flag(_K.SATURATED), flag(_K.GUARDED),
        flag(_K.BLOWN_UP), flag(_K.INFEASIBLE), flag(_K.DIVERGED), v[INDEX[_K.POSTURE_AGE]],
        int(v[INDEX[_K.REJECTED]]), v[INDEX[_K.SOLVE_TIME]], int(v[INDEX[_K.FALLBACKS]]))


def read_controller_state(raw: bytes) -> ControllerState:
    """One message (raises :class:`BadMessageError` for another layout or a bad code)."""
    found = _stencil().unpack(raw)
    if found is None:
        raise BadMessageError(RejectReason.MALFORMED,
                              f"not the controller state layout ({len(STATE_NAMES)} names "
                              f"{STATE_NAMES[0]!r}... in frame {WORLD_FRAME!r})")
    return state_of(*found)


@dataclass(frozen=True)
class StateColumns:
    """A whole topic read back: the stamps (ns) and each name's values, in the messages'
    order."""

    stamps_ns: IntArray
    values: FloatArray
    """Shape (n, len(STATE_NAMES))."""

    def column(self, name: str) -> FloatArray:
        """The values of one of :data:`STATE_NAMES`."""
        return self.values[:, INDEX[name]]

    def flags(self, name: str) -> BoolArray:
        """A flag's values."""
        return np.asarray(self.column(name) == 1.0, dtype=np.bool_)

    def counts(self, name: str) -> IntArray:
        """A count's values."""
        return self.column(name).astype(np.int64)

    def modes(self) -> tuple[str, ...]:
        """The modes, by name."""
        return tuple(MODES[code] for code in self.counts(_K.MODE).tolist())


Decoded = Callable[[bytes], tuple[int, Sequence[str], Sequence[float]]]
"""A message library's reading of one message: its stamp (ns), names and positions."""


_LATER = {_K.SOLVE_TIME: math.nan, _K.FALLBACKS: 0.0}
"""The names a recording made before the mpc law lacks, with what they mean there."""


def state_row(names: Sequence[str], positions: Sequence[float]) -> list[float]:
    """The values of a message of another layout, by joint name (a :class:`BadMessageError`
    naming the first name it lacks)."""
    by_name = _LATER | dict(zip(names, positions, strict=False))
    missing = [name for name in STATE_NAMES if name not in by_name]
    if missing:
        raise BadMessageError(RejectReason.MALFORMED, f"no joint {missing[0]!r}")
    return [float(by_name[name]) for name in STATE_NAMES]


def read_state_columns(payloads: Sequence[bytes], decode: Decoded | None = None
                       ) -> StateColumns:
    """Every message of a topic at once; one of another layout (another frame, more names,
    another order: a bag from another tool) through ``decode`` by name, or, without it, a
    :class:`BadMessageError`, as for a bad code."""
    recs, matched = cdr.unpack(state_layout(), payloads)
    count = len(payloads)
    stamps = np.zeros(count, dtype=np.int64)
    values = np.zeros((count, len(STATE_NAMES)), dtype=np.float64)
    stamps[matched] = cdr.stamps(recs)
    values[matched] = recs["position"]
    for i in np.flatnonzero(~matched).tolist():
        if decode is None:
            raise BadMessageError(RejectReason.MALFORMED,
                                  f"message {i} is not of the controller state layout")
        stamps[i], names, positions = decode(payloads[i])
        values[i] = state_row(names, positions)
    _refuse_bad(values)
    return StateColumns(stamps, values)
