"""The bag layer's errors: one class, :class:`BagError`, for a bag that is missing, damaged or
lacks what is asked of it (every verb maps it to exit code 2).
"""

from __future__ import annotations

from pathlib import Path

from fwds_kinematics.errors import FwdsError


class BagError(FwdsError):
    """A bag is missing, unreadable, or lacks what a run's analysis needs.

    ``path`` is the bag (directory or file) and ``problem`` says what is missing or damaged.
    """

    def __init__(self, path: Path, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")
