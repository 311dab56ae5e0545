"""Which kinematic model a car obeys: in a module of its own, without numpy, so that the topic
contract (its drive joint per model) loads without it."""

from __future__ import annotations

import enum


class ModelKind(enum.Enum):
    """Which kinematic model a car obeys."""

    FWDS = "fwds"
    """Front-wheel driving and steering, eq. (4): ``nu`` is the front wheel's rolling speed."""
    CONVENTIONAL = "conventional"
    """Rear-wheel drive with passive steered front wheels, eq. (2): ``nu`` is the rear speed."""
