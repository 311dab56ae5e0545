"""A follower's slot and gains as ROS parameters that may change while the controller runs.

``slot.distance`` (m, > 0), ``slot.bearing`` (rad, [-pi, pi]) and the law's ``gains.*`` (> 0)
are the node's only writable parameters. A value set (``ros2 param set``, ``fwds param set``,
or the scenario's timeline, which the node applies itself at the exact step) is checked here
and refused with its reason, or accepted: the slot then moves from where it is to the new
value within the transition limits (``transition.*``,
:class:`fwds_kinematics.reshape.MovingSlot`), from the step the node is at, as the batch
engines move it; new gains hold from that step (:mod:`fwds_kinematics.retune`). Every
accepted change is on ``/parameter_events``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.reshape import MovingSlot, SlotChange, SlotPlan, TransitionLimits
from fwds_kinematics.retune import GainChange
from fwds_sim.ros.params import POSITIVE, Parameters, Range, checked_number

DISTANCE = "slot.distance"
BEARING = "slot.bearing"
BEARINGS = Range(-math.pi, math.pi)
"""The bearings a slot may have (rad)."""


def read_slot(p: Parameters) -> Slot:
    """``slot.distance`` and ``slot.bearing``, declared writable."""
    return Slot(p.number(DISTANCE, "slot distance l (m), eq. (11); may be set while running",
                         None, POSITIVE, live=True),
                p.number(BEARING, "slot bearing varphi (rad), eq. (11); may be set while "
                         "running", None, BEARINGS, live=True))


def read_limits(p: Parameters, max_speed: float, distance: float) -> TransitionLimits:
    """``transition.distance_rate`` (m/s) and ``transition.bearing_rate`` (rad/s), by
    default a fifth of the car's top speed, and that speed across the slot's distance."""
    rate = p.number("transition.distance_rate", "how fast the slot's distance changes (m/s)",
                    0.2 * max_speed, POSITIVE)
    return TransitionLimits(rate, p.number("transition.bearing_rate", "how fast the slot's "
                                           "bearing changes (rad/s)", rate / distance,
                                           POSITIVE))


def read_plan(p: Parameters, limits: TransitionLimits) -> SlotPlan | None:
    """The follower's timeline: ``events.steps`` (in order) with ``events.distances`` and
    ``events.bearings``, one each (None without)."""
    steps = p.integers("events.steps", "the steps at which the slot changes, in order")
    distances = p.numbers("events.distances", "the slot distance (m) from each of those "
                          "steps", POSITIVE, default=())
    bearings = p.numbers("events.bearings", "the slot bearing (rad) from each of those steps",
                         BEARINGS, default=())
    if len(distances) != len(steps) or len(bearings) != len(steps):
        raise p.error("events.distances", f"as many distances and bearings as events.steps "
                      f"({len(steps)})", (len(distances), len(bearings)))
    if list(steps) != sorted(steps):
        raise p.error("events.steps", "steps in order", list(steps))
    if not steps:
        return None
    return SlotPlan(tuple(SlotChange(step, Slot(distance, bearing))
                          for step, distance, bearing in zip(steps, distances, bearings,
                                                             strict=True)), limits)


class LiveSlot:
    """The slot of a running controller ``node``: :meth:`at` a step, with its rates; the
    timeline applied by :meth:`apply_due`; ``step_now`` says which step a change set from
    outside starts at."""

    def __init__(self, node: Node, slot: Slot, limits: TransitionLimits, dt: float,
                 plan: SlotPlan | None, step_now: Callable[[], int]) -> None:
        self._node = node
        self._moving = MovingSlot(slot, limits, dt)
        self._pending = list(plan.changes) if plan is not None else []
        self._step_now = step_now
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._changed)

    def at(self, step: int) -> Slot:
        """The slot at ``step``."""
        return self._moving.at(step)

    def apply_due(self, step: int) -> None:
        """Set the slot parameters of every timeline change due by ``step``."""
        while self._pending and self._pending[0].step <= step:
            slot = self._pending.pop(0).slot
            result = self._node.set_parameters_atomically([
                Parameter(DISTANCE, value=float(slot.distance)),  # type: ignore[no-untyped-call]
                Parameter(BEARING, value=float(slot.bearing))])  # type: ignore[no-untyped-call]
            if not result.successful:  # the scenario's values were checked: not expected
                self._node.get_logger().error(  # type: ignore[no-untyped-call]
                    f"the timeline's slot was refused: {result.reason}")

    def _check(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            valid = {DISTANCE: POSITIVE, BEARING: BEARINGS}.get(parameter.name)
            if valid is not None and checked_number(parameter.value, valid) is None:
                return SetParametersResult(
                    successful=False,
                    reason=f"{parameter.name}: {valid.describe(False)}, not "
                           f"{parameter.value!r}")
        return SetParametersResult(successful=True)

    def _changed(self, parameters: Sequence[Parameter]) -> None:
        values = {p.name: float(p.value) for p in parameters if p.name in (DISTANCE, BEARING)}
        if not values:
            return
        target = self._moving.target
        slot = Slot(values.get(DISTANCE, float(target.distance)),
                    values.get(BEARING, float(target.bearing)))
        step = self._step_now()
        self._moving.change(step, slot)
        self._node.get_logger().info(  # type: ignore[no-untyped-call]
            f"slot {slot.distance:g} m at {math.degrees(float(slot.bearing)):g} deg from step "
            f"{step}")


GAINS_PREFIX = "gains."


def read_retunes(p: Parameters, controller: ControllerSpec) -> tuple[GainChange, ...]:
    """The follower's gain timeline: ``retune.steps`` (in order) and, per gain of its law,
    ``retune.<gain>`` (one value each)."""
    steps = p.integers("retune.steps", "the steps at which the gains change, in order")
    if list(steps) != sorted(steps):
        raise p.error("retune.steps", "steps in order", list(steps))
    names = [f.name for f in dataclasses.fields(controller.gains)]
    columns = {name: p.numbers(f"retune.{name}", f"gain {name} from each of those steps",
                               POSITIVE, default=()) for name in names}
    for name, values in columns.items():
        if len(values) != len(steps):
            raise p.error(f"retune.{name}", f"one value per step of retune.steps "
                          f"({len(steps)})", list(values))
    gains: Any = controller.gains  # one law's gains dataclass
    return tuple(GainChange(step, dataclasses.replace(
        gains, **{name: columns[name][i] for name in names})) for i, step in enumerate(steps))


class LiveGains:
    """The gains of a running controller ``node``'s law: :attr:`controller` is the law with
    them; the timeline's changes applied by :meth:`apply_due`."""

    def __init__(self, node: Node, controller: ControllerSpec,
                 changes: tuple[GainChange, ...]) -> None:
        self._node = node
        self.controller = controller
        self._pending = list(changes)
        self._names = [f.name for f in dataclasses.fields(controller.gains)]
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._changed)

    def apply_due(self, step: int) -> None:
        """Set the gain parameters of every timeline change due by ``step``."""
        while self._pending and self._pending[0].step <= step:
            gains = self._pending.pop(0).gains
            result = self._node.set_parameters_atomically([
                Parameter(GAINS_PREFIX + name, value=float(getattr(gains, name)))  # type: ignore[no-untyped-call]
                for name in self._names])
            if not result.successful:  # the scenario's values were checked: not expected
                self._node.get_logger().error(  # type: ignore[no-untyped-call]
                    f"the timeline's gains were refused: {result.reason}")

    def _check(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if (parameter.name.startswith(GAINS_PREFIX)
                    and checked_number(parameter.value, POSITIVE) is None):
                return SetParametersResult(
                    successful=False, reason=f"{parameter.name}: {POSITIVE.describe(False)}, "
                                             f"not {parameter.value!r}")
        return SetParametersResult(successful=True)

    def _changed(self, parameters: Sequence[Parameter]) -> None:
        changed: dict[str, Any] = {
            p.name.removeprefix(GAINS_PREFIX): float(p.value) for p in parameters
            if p.name.startswith(GAINS_PREFIX)}
        if changed:
            self.controller = dataclasses.replace(
                self.controller, gains=dataclasses.replace(self.controller.gains, **changed))
            self._node.get_logger().info(  # type: ignore[no-untyped-call]
                f"gains {self.controller.gains}")
