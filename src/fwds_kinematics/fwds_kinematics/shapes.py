"""Named formation shapes: the slots (eq. 11) of ``count`` followers round the robot they follow.

A shape is a list of points in the followed robot's frame (m; x ahead, y to the left). The point
``(bx, by)`` is the slot ``distance = hypot(bx, by)``, ``bearing = atan2(-by, -bx)``: eq. (11)
puts the target at the followed robot's front point minus ``distance`` along
``theta + bearing``, so bearing 0 is straight behind and +90 deg is to the right.

Every shape keeps every two of its points, and every point and the followed robot (the origin),
at least ``spacing`` apart. Points are listed nearest rows first, left before right, so that the
first followers of a shape take the places nearest the robot they follow.

- ``line``: abreast, beside the followed robot, left and right in turn;
- ``column``: in file, straight behind;
- ``v``: two arms at 45 deg behind, left and right in turn;
- ``triangle``: rows behind, each one robot wider, in equilateral triangles (the paper's
  triangle is its first row);
- ``diamond``: a square lattice turned 45 deg, the followed robot at its front corner, filled
  from the front;
- ``ring``: a circle round the followed robot, starting straight behind;
- ``grid``: rows of ``ceil(sqrt(count))`` behind.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.formation import Slot


class Shape(enum.Enum):
    """A named layout of slots (see the module)."""

    LINE = "line"
    COLUMN = "column"
    V = "v"
    TRIANGLE = "triangle"
    DIAMOND = "diamond"
    RING = "ring"
    GRID = "grid"


def _side(i: int) -> float:
    """Left (+1) for even ``i``, right (-1) for odd: the order of two-sided shapes."""
    return 1.0 if i % 2 == 0 else -1.0


def _line(count: int, spacing: float) -> list[tuple[float, float]]:
    return [(0.0, _side(i) * spacing * (i // 2 + 1)) for i in range(count)]


def _column(count: int, spacing: float) -> list[tuple[float, float]]:
    return [(-spacing * (i + 1), 0.0) for i in range(count)]


def _v(count: int, spacing: float) -> list[tuple[float, float]]:
    arm = math.radians(45.0)
    return [(-spacing * (i // 2 + 1) * math.cos(arm), _side(i) * spacing * (i // 2 + 1)
             * math.sin(arm)) for i in range(count)]


def _triangle(count: int, spacing: float) -> list[tuple[float, float]]:
    points: list[tuple[float, float]] = []
    row = 1
    while len(points) < count:
        # Row r: r + 1 robots spacing apart, r row heights behind, centred.
        points += [(-row * spacing * math.sqrt(3.0) / 2.0, spacing * (row / 2.0 - k))
                   for k in range(row + 1)]
        row += 1
    return points[:count]


def _diamond(count: int, spacing: float) -> list[tuple[float, float]]:
    # Lattice (a, b) of the smallest square that holds them: a steps back-left, b back-right;
    # filled from the front, nearest rows (a + b) first, each from its middle out, left first.
    size = math.ceil(math.sqrt(count + 1))
    cells = sorted(((a, b) for a in range(size) for b in range(size) if a or b),
                   key=lambda cell: (cell[0] + cell[1], abs(cell[0] - cell[1]), -cell[0]))
    step = spacing / math.sqrt(2.0)
    return [(-(a + b) * step, (a - b) * step) for a, b in cells[:count]]


def _ring(count: int, spacing: float) -> list[tuple[float, float]]:
    # Chords of at least the spacing: radius = spacing up to six robots.
    radius = spacing if count <= 6 else spacing / (2.0 * math.sin(math.pi / count))
    return [(radius * math.cos(math.pi + 2.0 * math.pi * i / count),
             radius * math.sin(math.pi + 2.0 * math.pi * i / count)) for i in range(count)]


def _grid(count: int, spacing: float) -> list[tuple[float, float]]:
    columns = math.ceil(math.sqrt(count))
    return [(-spacing * (i // columns + 1), spacing * ((columns - 1) / 2 - i % columns))
            for i in range(count)]


_LAYOUTS = {Shape.LINE: _line, Shape.COLUMN: _column, Shape.V: _v, Shape.TRIANGLE: _triangle,
            Shape.DIAMOND: _diamond, Shape.RING: _ring, Shape.GRID: _grid}


def shape_points(shape: Shape, count: int, spacing: float) -> FloatArray:
    """The ``count`` slots of ``shape``, ``spacing`` (m) apart, as points in the followed
    robot's frame: shape ``(count, 2)``, in the order followers take them."""
    if count < 1 or not spacing > 0.0:
        raise ValueError(f"a shape needs count >= 1 and spacing > 0, got {count}, {spacing}")
    return np.array(_LAYOUTS[shape](count, spacing), dtype=float).reshape(count, 2)


def extent(points: FloatArray) -> float:
    """How far the farthest of ``points`` (``(n, 2)``) is from the followed robot (m)."""
    return float(np.max(np.hypot(points[:, 0], points[:, 1])))


def point_slot(x: float, y: float) -> Slot:
    """The slot (distance m, bearing rad) whose eq. (11) target is the point ``(x, y)`` of the
    followed robot's frame."""
    return Slot(math.hypot(x, y), math.atan2(-y, -x))


def slot_point(slot: Slot) -> tuple[float, float]:
    """The point of the followed robot's frame that ``slot`` puts the target at."""
    return (-float(slot.distance) * math.cos(float(slot.bearing)),
            -float(slot.distance) * math.sin(float(slot.bearing)))


def shape_slots(shape: Shape, count: int, spacing: float) -> list[Slot]:
    """:func:`shape_points` as slots."""
    return [point_slot(float(x), float(y)) for x, y in shape_points(shape, count, spacing)]
