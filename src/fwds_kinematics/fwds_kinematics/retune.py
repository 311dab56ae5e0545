"""Retuning a follower while it runs: its law's gains changed from a step on.

The gains are those of the follower's law (:mod:`fwds_kinematics.controllers`, one dataclass
per law); the law and its reference stay. A change takes effect at the step it names, before
that step's control, in the batch engines and in the controller node alike (there, as the
node's ``gains.*`` parameters).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.reshape import check_step_order


@dataclass(frozen=True)
class GainChange:
    """A follower's gains (its law's gains dataclass) from step ``step`` on."""

    step: int
    gains: Any


def controllers_by_step(controller: ControllerSpec, changes: tuple[GainChange, ...]
                        ) -> list[tuple[int, ControllerSpec]]:
    """The follower's controller from each step on: ``(0, controller)`` and one entry per
    change, in step order."""
    check_step_order([change.step for change in changes], "gain changes")
    return [(0, controller), *((change.step, dataclasses.replace(controller, gains=change.gains))
                               for change in changes)]


def controller_at(schedule: list[tuple[int, ControllerSpec]], step: int) -> ControllerSpec:
    """The controller of ``schedule`` (:func:`controllers_by_step`) at ``step``."""
    current = schedule[0][1]
    for start, controller in schedule:
        if start > step:
            break
        current = controller
    return current
