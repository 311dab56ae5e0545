"""Changing a formation while it runs: which follower takes which new slot, and how a slot
moves to its new value (a transition, not a jump).

Slots are eq. (11)'s ``(distance l, bearing varphi)`` (m, rad) of :mod:`formation`; the points
are those of :mod:`shapes` (the followed robot's frame, m).

**Assignment.** When the formation switches shape, follower ``i`` (now at point ``p_i``) takes
new slot ``a(i)`` so that the total travel ``sum_i |q_a(i) - p_i|`` is least: a linear
assignment, solved exactly (scipy's ``linear_sum_assignment``). Exact ties go to the assignment
that keeps the followers nearest the new shape's order (least ``sum_i |a(i) - i|``); a tie in
that too is broken by the solver, which is deterministic.

**Transition.** A slot moves from ``(l0, varphi0)`` to ``(l1, varphi1)`` along a straight line
in ``(l, varphi)``, the bearing the short way round, at rates within the limits
``|l'| <= distance_rate`` and ``|varphi'| <= bearing_rate``, both arriving at once: it takes
``T = max(|dl| / distance_rate, |dvarphi| / bearing_rate)``. The target therefore never
passes nearer the followed robot than ``min(l0, l1)``, and its position is a function of the
time since the change alone, so a node and the batch engine compute the same slot at the same
step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fwds_kinematics.angles import wrap
from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.formation import Slot

TIE_WEIGHT = 1e-9
"""Weight (m per index step) of the tie-break in the assignment's cost: small enough that no
assignment more than ``TIE_WEIGHT * count**2`` m longer than the least can win by it."""


def least_travel(start: FloatArray, goals: FloatArray) -> IntArray:
    """Which of ``goals`` (``(m, 2)`` points) each of the ``start`` points (``(n, 2)``,
    ``n <= m``) takes, as an index per start point, so that the total distance travelled is
    least (ties: see the module)."""
    from scipy.optimize import linear_sum_assignment

    start = np.asarray(start, dtype=float).reshape(-1, 2)
    goals = np.asarray(goals, dtype=float).reshape(-1, 2)
    if start.shape[0] > goals.shape[0]:
        raise ValueError(f"{start.shape[0]} followers for {goals.shape[0]} slots")
    travel = np.hypot(start[:, None, 0] - goals[None, :, 0], start[:, None, 1] - goals[None, :, 1])
    rows = np.arange(start.shape[0])[:, None]
    columns = np.arange(goals.shape[0])[None, :]
    _, taken = linear_sum_assignment(travel + TIE_WEIGHT * np.abs(columns - rows))
    return np.asarray(taken, dtype=np.int64)


@dataclass(frozen=True)
class TransitionLimits:
    """How fast a slot may change: ``distance_rate`` (m/s) and ``bearing_rate`` (rad/s),
    both > 0."""

    distance_rate: float
    bearing_rate: float

    def __post_init__(self) -> None:
        for name in ("distance_rate", "bearing_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"TransitionLimits.{name} must be a finite number > 0, "
                                 f"got {value!r}")


@dataclass(frozen=True)
class SlotTransition:
    """A slot moving from ``start`` to ``end``, starting at time ``t0`` (s), within
    ``limits`` (see the module)."""

    start: Slot
    end: Slot
    t0: float
    limits: TransitionLimits

    @property
    def turn(self) -> float:
        """The bearing's change (rad), the short way round: in [-pi, pi)."""
        return float(wrap(np.asarray(float(self.end.bearing) - float(self.start.bearing))))

    @property
    def duration(self) -> float:
        """How long the move takes (s); 0 for no change."""
        stretch = abs(float(self.end.distance) - float(self.start.distance))
        return max(stretch / self.limits.distance_rate, abs(self.turn) / self.limits.bearing_rate)

    def progress(self, t: float) -> float:
        """The fraction of the move done at time ``t``: 0 before ``t0``, 1 from its end."""
        duration = self.duration
        if duration == 0.0:
            return 1.0 if t >= self.t0 else 0.0
        return min(max((t - self.t0) / duration, 0.0), 1.0)

    def at(self, t: float) -> Slot:
        """The slot at time ``t`` (s)."""
        s = self.progress(t)
        distance = float(self.start.distance) + s * (float(self.end.distance)
                                                     - float(self.start.distance))
        return Slot(distance, float(wrap(np.asarray(float(self.start.bearing) + s * self.turn))))

    def rates(self, t: float) -> tuple[float, float]:
        """``(l', varphi')`` at time ``t`` (m/s, rad/s): constant during the move, 0 outside it."""
        duration = self.duration
        if duration == 0.0 or not self.t0 <= t < self.t0 + duration:
            return 0.0, 0.0
        return ((float(self.end.distance) - float(self.start.distance)) / duration,
                self.turn / duration)


def check_step_order(steps: Sequence[int], what: str) -> None:
    """Refuse (ValueError naming ``what``) steps that are not in order from 0."""
    if list(steps) != sorted(steps) or any(step < 0 for step in steps):
        raise ValueError(f"{what} must be in step order from 0, got {list(steps)}")


@dataclass(frozen=True)
class SlotChange:
    """A new slot for a follower from step ``step`` on: its transition starts there, or with
    ``jump`` it is there at once (a follower re-anchored behind another robot keeps its place:
    its slot jumps while its target does not)."""

    step: int
    slot: Slot
    jump: bool = False


@dataclass(frozen=True)
class SlotPlan:
    """A follower's slot changes over a run, in step order, each moving within ``limits``
    from wherever the slot is at its step."""

    changes: tuple[SlotChange, ...]
    limits: TransitionLimits

    def __post_init__(self) -> None:
        check_step_order([change.step for change in self.changes], "SlotPlan.changes")


class MovingSlot:
    """A slot as a run moves it: :meth:`change` starts a transition (within ``limits``) at a
    step from where the slot is then, :meth:`at` says where it is at a step, with its rates.
    Steps are of ``dt`` (s); the controller node and the batch engines both use this."""

    def __init__(self, slot: Slot, limits: TransitionLimits, dt: float) -> None:
        here = Slot(float(slot.distance), float(slot.bearing))
        self._move = SlotTransition(here, here, 0.0, limits)
        self._dt = dt

    @property
    def target(self) -> Slot:
        """Where the slot is going (where it is, once there)."""
        return self._move.end

    def change(self, step: int, slot: Slot) -> None:
        """Move towards ``slot`` from step ``step`` on."""
        here = self.at(step)
        self._move = SlotTransition(Slot(here.distance, here.bearing),
                                    Slot(float(slot.distance), float(slot.bearing)),
                                    step * self._dt, self._move.limits)

    def jump(self, step: int, slot: Slot) -> None:
        """Be at ``slot`` from step ``step`` on, without a transition."""
        here = Slot(float(slot.distance), float(slot.bearing))
        self._move = SlotTransition(here, here, step * self._dt, self._move.limits)

    def apply(self, step: int, change: SlotChange) -> None:
        """Take ``change`` at ``step``: :meth:`jump` or :meth:`change` as it says."""
        (self.jump if change.jump else self.change)(step, change.slot)

    def at(self, step: int) -> Slot:
        """The slot at step ``step``, with its rates (0 unless moving)."""
        t = step * self._dt
        slot = self._move.at(t)
        distance_rate, bearing_rate = self._move.rates(t)
        return Slot(slot.distance, slot.bearing, distance_rate, bearing_rate)


def plan_table(slot: Slot, plan: SlotPlan, steps: int, dt: float) -> FloatArray:
    """The slot ``(l, varphi, l', varphi')`` at each step ``0..steps`` of a follower that starts
    on ``slot`` and follows ``plan``: shape ``(steps + 1, 4)``."""
    moving = MovingSlot(slot, plan.limits, dt)
    pending = list(plan.changes)
    table = np.empty((steps + 1, 4))
    for k in range(steps + 1):
        while pending and pending[0].step <= k:
            moving.apply(k, pending.pop(0))
        now = moving.at(k)
        table[k] = (now.distance, now.bearing, now.distance_rate, now.bearing_rate)
    return table
