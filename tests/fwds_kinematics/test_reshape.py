"""Reshaping a running formation (reshape.py): the least-travel assignment against brute
force, and slot transitions within their limits, by finite differences."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from fwds_kinematics.formation import Slot
from fwds_kinematics.reshape import TIE_WEIGHT, SlotTransition, TransitionLimits, least_travel
from fwds_kinematics.shapes import Shape, shape_points


def _travel(start: np.ndarray, goals: np.ndarray, taken: tuple[int, ...] | np.ndarray) -> float:
    return float(sum(math.dist(start[i], goals[j]) for i, j in enumerate(taken)))


@pytest.mark.parametrize("seed", range(40))
def test_the_assignment_travels_least_as_brute_force_finds(seed: int) -> None:
    rng = np.random.default_rng(seed)
    followers = int(rng.integers(1, 7))
    start = rng.uniform(-5, 5, (followers, 2))
    goals = rng.uniform(-5, 5, (followers + int(rng.integers(0, 3)), 2))
    taken = least_travel(start, goals)
    assert len(set(taken.tolist())) == followers
    best = min(_travel(start, goals, p)
               for p in itertools.permutations(range(len(goals)), followers))
    assert _travel(start, goals, taken) <= best + TIE_WEIGHT * followers**2


def test_between_shapes_the_assignment_travels_least_as_brute_force_finds() -> None:
    for old, new in itertools.permutations(Shape, 2):
        start, goals = shape_points(old, 6, 2.0), shape_points(new, 6, 2.0)
        best = min(_travel(start, goals, p) for p in itertools.permutations(range(6)))
        assert _travel(start, goals, least_travel(start, goals)) <= best + TIE_WEIGHT * 36


def test_an_exact_tie_keeps_the_followers_in_the_new_shapes_order() -> None:
    # Both ways cost the same: each follower is as far from either goal.
    goals = np.array([(0.5, 1.0), (0.5, -1.0)])
    assert least_travel(np.array([(0.0, 0.0), (1.0, 0.0)]), goals).tolist() == [0, 1]
    assert least_travel(np.array([(1.0, 0.0), (0.0, 0.0)]), goals).tolist() == [0, 1]
    same = shape_points(Shape.RING, 5, 2.0)
    assert least_travel(same, same).tolist() == [0, 1, 2, 3, 4]


def test_more_followers_than_slots_is_refused() -> None:
    with pytest.raises(ValueError, match="3 followers for 2 slots"):
        least_travel(np.zeros((3, 2)), np.zeros((2, 2)))


LIMITS = TransitionLimits(distance_rate=0.4, bearing_rate=math.radians(20.0))


@pytest.mark.parametrize(("start", "end"), [
    (Slot(1.9, math.radians(-45)), Slot(3.8, 0.0)),
    (Slot(2.0, math.radians(170)), Slot(2.0, math.radians(-170))),
    (Slot(4.0, 0.3), Slot(1.0, -2.5)),
    (Slot(1.5, 1.0), Slot(1.5, 1.0)),
])
def test_a_transition_moves_within_its_limits_from_start_to_end(start: Slot, end: Slot) -> None:
    move = SlotTransition(start, end, t0=2.0, limits=LIMITS)
    assert move.at(1.0) == move.at(2.0)
    assert math.isclose(move.at(2.0).distance, start.distance)
    assert math.isclose(math.cos(move.at(2.0).bearing - start.bearing), 1.0)
    finish = move.at(2.0 + move.duration)
    assert math.isclose(finish.distance, end.distance, abs_tol=1e-12)
    assert math.isclose(math.cos(finish.bearing - end.bearing), 1.0, abs_tol=1e-12)
    times = np.linspace(1.0, 3.0 + move.duration, 4001)
    slots = [move.at(float(t)) for t in times]
    distances = np.array([s.distance for s in slots], dtype=float)
    bearings = np.unwrap(np.array([s.bearing for s in slots], dtype=float))
    h = times[1] - times[0]
    assert np.all(np.abs(np.diff(distances)) <= LIMITS.distance_rate * h * (1 + 1e-9))
    assert np.all(np.abs(np.diff(bearings)) <= LIMITS.bearing_rate * h * (1 + 1e-9))
    assert distances.min() >= min(start.distance, end.distance) - 1e-12
    # The rates it states are the finite differences of its slots, inside the move.
    for t in np.linspace(2.0, 2.0 + move.duration, 7)[1:-1]:
        dl, dphi = move.rates(float(t))
        ahead, behind = move.at(float(t) + 1e-6), move.at(float(t) - 1e-6)
        assert math.isclose(dl, (ahead.distance - behind.distance) / 2e-6, abs_tol=1e-6)
        turn = math.remainder(ahead.bearing - behind.bearing, math.tau)
        assert math.isclose(dphi, turn / 2e-6, abs_tol=1e-6)
    assert move.rates(1.0) == (0.0, 0.0) == move.rates(2.0 + move.duration + 1.0)


def test_a_transition_takes_as_long_as_its_slower_limit_allows_and_turns_the_short_way() -> None:
    move = SlotTransition(Slot(2.0, math.radians(170)), Slot(2.4, math.radians(-170)), 0.0,
                          LIMITS)
    assert math.isclose(move.turn, math.radians(20.0))
    assert math.isclose(move.duration, max(0.4 / 0.4, 1.0))
    stretch = SlotTransition(Slot(1.0, 0.0), Slot(3.0, 0.1), 0.0, LIMITS)
    assert math.isclose(stretch.duration, 2.0 / 0.4)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_limits_that_are_not_positive_and_finite_are_refused(bad: float) -> None:
    with pytest.raises(ValueError, match="distance_rate must be a finite number > 0"):
        TransitionLimits(bad, 1.0)
