"""The paper's own numbers, as printed, so the reproduction needs nothing outside the repository.

Source: "Formation control for car-like mobile robots using front-wheel driving and steering",
section "Prototype experiments": Table 1 ("Experiment data of circle trajectory of the leader
robot with two follower robots") and the text around it, which states the leader's inputs;
section "Simulations of circle trajectory tracking": the followers' desired bearings.
Positions in m, times in s, in the paper's floor frame. The table's "Follower I" and
"Follower2" are the shipped scenario's ``follower1`` and ``follower2``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Point:
    """A position on the floor (m)."""

    x: float
    y: float


@dataclass(frozen=True)
class TableRow:
    """One row of Table 1: the time (s) and each robot's front-point position."""

    time: float
    leader: Point
    follower1: Point
    follower2: Point


TABLE1: tuple[TableRow, ...] = (
    TableRow(0.0, Point(1.10, 1.05), Point(0.84, 0.63), Point(1.49, 0.73)),
    TableRow(15.0, Point(1.39, 1.78), Point(0.92, 1.33), Point(1.38, 1.39)),
    TableRow(30.0, Point(2.03, 2.07), Point(1.54, 2.17), Point(1.71, 1.81)),
    TableRow(45.0, Point(2.81, 1.81), Point(2.53, 2.21), Point(2.37, 1.12)),
    TableRow(60.0, Point(2.98, 1.12), Point(3.31, 1.55), Point(2.83, 1.46)),
    TableRow(75.0, Point(2.82, 0.38), Point(3.12, 0.61), Point(2.70, 0.78)),
    TableRow(90.0, Point(2.11, 0.08), Point(2.49, -0.12), Point(2.45, 0.38)),
    TableRow(105.0, Point(1.45, 0.32), Point(1.55, -0.07), Point(1.82, 0.32)),
    TableRow(120.0, Point(1.12, 0.95), Point(0.92, 0.61), Point(1.29, 0.68)),
)
"""Table 1, row by row."""

TABLE1_FOLLOWERS = ("follower1", "follower2")
"""The table's follower columns, by the shipped scenario's robot names."""

STATED_SIMULATION_BEARING_DEG = 45.0
"""The desired bearing the simulation's text gives both followers (deg)."""

STATED_EXPERIMENT_NU = 0.8
"""The leader's linear velocity the experiment's text states (m/s)."""
STATED_EXPERIMENT_OMEGA = 0.4
"""The leader's angular velocity the experiment's text states (rad/s)."""
