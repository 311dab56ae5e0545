"""Retuning a follower while it runs: its law or its law's gains changed from a step on.

The gains are those of the follower's law (:mod:`fwds_kinematics.controllers`, one dataclass
per law). A change may switch the law too (the memory carries over: the trailer, the frame),
never the reference it tracks. A change takes effect at the step it names, before that step's
control, in the batch engines and in the controller node alike (there, as the node's
``controller`` and ``gains.*`` parameters).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.reshape import check_step_order


@dataclass(frozen=True)
class ControllerChange:
    """A follower's controller (its law and gains; the same reference) from step ``step``
    on."""

    step: int
    controller: ControllerSpec


def controllers_by_step(controller: ControllerSpec, changes: tuple[ControllerChange, ...]
                        ) -> list[tuple[int, ControllerSpec]]:
    """The follower's controller from each step on: ``(0, controller)`` and one entry per
    change, in step order (ValueError for a change of reference)."""
    check_step_order([change.step for change in changes], "controller changes")
    for change in changes:
        if change.controller.reference is not controller.reference:
            raise ValueError(f"a controller change keeps the reference "
                             f"({controller.reference.value}), got "
                             f"{change.controller.reference.value} at step {change.step}")
    return [(0, controller), *((change.step, change.controller) for change in changes)]


def controller_at(schedule: list[tuple[int, ControllerSpec]], step: int) -> ControllerSpec:
    """The controller of ``schedule`` (:func:`controllers_by_step`) at ``step``."""
    current = schedule[0][1]
    for start, controller in schedule:
        if start > step:
            break
        current = controller
    return current


def laws_run(controller: ControllerSpec, changes: tuple[ControllerChange, ...]
             ) -> tuple[ControllerName, ...]:
    """The laws a follower runs, its first one first, without repeats."""
    return tuple(dict.fromkeys([controller.name, *(c.controller.name for c in changes)]))


def gain_union(controller: ControllerSpec, laws: tuple[ControllerName, ...]) -> dict[str, float]:
    """Every gain of ``laws`` by name: ``controller``'s own, then each other law's defaults
    for the names not yet given (what a controller node that may switch among ``laws``
    declares)."""
    union = {f.name: float(getattr(controller.gains, f.name))
             for f in dataclasses.fields(controller.gains)}
    for law in laws:
        defaults = LAWS[law].gains_type()
        for f in dataclasses.fields(defaults):
            union.setdefault(f.name, float(getattr(defaults, f.name)))
    return union
