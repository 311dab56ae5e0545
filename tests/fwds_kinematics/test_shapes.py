"""Named formation shapes (shapes.py): spacing kept, the points they name, eq. (11) slots."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from fwds_kinematics.formation import Slot, target_point
from fwds_kinematics.shapes import Shape, point_slot, shape_points, shape_slots, slot_point
from fwds_kinematics.state import Posture

SPACING = 1.7


@pytest.mark.parametrize("shape", list(Shape))
@pytest.mark.parametrize("count", [1, 2, 3, 4, 5, 6, 7, 9, 12, 25])
def test_every_shape_keeps_its_robots_and_the_one_followed_a_spacing_apart(
        shape: Shape, count: int) -> None:
    points = shape_points(shape, count, SPACING)
    assert points.shape == (count, 2)
    assert np.all(np.hypot(points[:, 0], points[:, 1]) >= SPACING * (1 - 1e-12))
    for a, b in itertools.combinations(points, 2):
        assert math.dist(a, b) >= SPACING * (1 - 1e-12)


@pytest.mark.parametrize("shape", list(Shape))
def test_a_slot_of_a_shape_puts_the_eq11_target_on_its_point(shape: Shape) -> None:
    # The followed robot at the origin heading along x: its frame is the world's.
    here = Posture(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))
    points = shape_points(shape, 7, SPACING)
    for (x, y), slot in zip(points, shape_slots(shape, 7, SPACING), strict=True):
        tx, ty = target_point(here, slot)
        assert abs(float(tx[0]) - x) < 1e-12 and abs(float(ty[0]) - y) < 1e-12
        assert np.allclose(slot_point(slot), (x, y), atol=1e-12)


def test_a_point_straight_behind_is_bearing_zero_and_one_to_the_right_plus_ninety() -> None:
    assert point_slot(-2.0, 0.0) == Slot(2.0, 0.0)
    right = point_slot(0.0, -1.5)
    assert right.distance == 1.5 and math.isclose(right.bearing, math.pi / 2)


def test_the_shapes_lie_where_their_names_say() -> None:
    column = shape_points(Shape.COLUMN, 3, SPACING)
    assert np.allclose(column, [(-SPACING, 0), (-2 * SPACING, 0), (-3 * SPACING, 0)])
    line = shape_points(Shape.LINE, 4, SPACING)
    assert np.allclose(line, [(0, SPACING), (0, -SPACING), (0, 2 * SPACING), (0, -2 * SPACING)])
    # The first row of the triangle: an equilateral triangle with the robot followed.
    first_row = shape_points(Shape.TRIANGLE, 2, SPACING)
    assert np.allclose(np.hypot(first_row[:, 0], first_row[:, 1]), SPACING)
    assert math.isclose(math.dist(*first_row), SPACING)
    # Three robots of a diamond and the one followed: a square turned 45 deg.
    diamond = shape_points(Shape.DIAMOND, 3, SPACING)
    assert np.allclose(diamond, [(-SPACING / math.sqrt(2), SPACING / math.sqrt(2)),
                                 (-SPACING / math.sqrt(2), -SPACING / math.sqrt(2)),
                                 (-SPACING * math.sqrt(2), 0.0)])
    ring = shape_points(Shape.RING, 8, SPACING)
    radii = np.hypot(ring[:, 0], ring[:, 1])
    assert np.allclose(radii, radii[0]) and np.allclose(ring[0], (-radii[0], 0.0))
    v = shape_points(Shape.V, 4, SPACING)
    assert np.allclose(np.degrees(np.arctan2(np.abs(v[:, 1]), -v[:, 0])), 45.0)


@pytest.mark.parametrize(("count", "spacing"), [(0, 1.0), (3, 0.0), (3, -1.0), (3, math.nan)])
def test_a_shape_of_no_robots_or_no_spacing_is_refused(count: int, spacing: float) -> None:
    with pytest.raises(ValueError, match="count >= 1 and spacing > 0"):
        shape_points(Shape.GRID, count, spacing)
