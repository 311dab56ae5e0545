"""A follower's slot and gains as ROS parameters that may change while the controller runs.

``slot.distance`` (m, > 0), ``slot.bearing`` (rad, [-pi, pi]), the law's ``gains.*`` (> 0)
and ``follows`` (one of the robots whose broadcasts it reads, ``followable``) are the node's
only writable parameters (declared ``live``: :attr:`fwds_sim.ros.params.
Parameters.live`). A value set (``ros2 param set``, ``fwds param set``, or the scenario's
timeline, which the node applies itself at the exact step) is checked against its range and
refused with the reason (:class:`LiveParameters`), or accepted: the slot then moves from where
it is to the new value within the transition limits (``transition.*``,
:class:`fwds_kinematics.reshape.MovingSlot`), from the step the node is at, as the batch
engines move it (:class:`LiveSlot`); new gains hold from that step (:class:`LiveGains`,
:mod:`fwds_kinematics.retune`); a new ``follows`` takes that robot's broadcast from that step
(:class:`LiveFollows`), and a slot set with it jumps there (the scenario's follows events
re-anchor the follower so: :mod:`fwds_kinematics.chains`). The timeline's sets due at one
step go in one atomic set. Every accepted change is on ``/parameter_events``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.reshape import MovingSlot, TransitionLimits
from fwds_kinematics.retune import gain_union
from fwds_sim.ros.params import POSITIVE, Parameters, Range, checked_number

DISTANCE = "slot.distance"
BEARING = "slot.bearing"
BEARINGS = Range(-math.pi, math.pi)
"""The bearings a slot may have (rad)."""
GAINS_PREFIX = "gains."
CONTROLLER = "controller"
FOLLOWS = "follows"

Timeline = tuple[tuple[int, dict[str, float | str]], ...]
"""Parameter sets due at steps, in step order: ``(step, {name: value})``."""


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


def read_timeline(p: Parameters, steps_name: str, columns: Mapping[str, str]) -> Timeline:
    """A timeline given as parallel arrays: ``steps_name`` (integers, in order) and, for
    each ``column -> target`` of ``columns``, the array ``column`` of the values the writable
    parameter ``target`` takes at those steps (each within ``target``'s range)."""
    steps = p.integers(steps_name, "the steps at which the parameters below change, in order")
    if list(steps) != sorted(steps):
        raise p.error(steps_name, "steps in order", list(steps))
    values = {target: p.numbers(column, f"{target} from each step of {steps_name}",
                                _range(p, target), default=())
              for column, target in columns.items()}
    for column, target in columns.items():
        if len(values[target]) != len(steps):
            raise p.error(column, f"one value per step of {steps_name} ({len(steps)})",
                          list(values[target]))
    return tuple((step, {target: values[target][i] for target in values})
                 for i, step in enumerate(steps))


def _range(p: Parameters, name: str) -> Range:
    """The range of the writable number ``name``."""
    valid = p.live[name]
    assert isinstance(valid, Range)  # a number's (a string's are choices)
    return valid


def read_follows(p: Parameters, robot: str) -> tuple[str, dict[str, float], Timeline]:
    """``follows`` (writable), the robots it may follow with their wheelbases
    (``followable``, ``followable_wheelbases``: the broadcasts the node reads), and the
    follows timeline (``refollow.steps``, ``refollow.robots``)."""
    followable = p.strings("followable", "the robots this follower may follow during the run "
                           "(whose posture broadcasts it reads)")
    if not followable or robot in followable:
        raise p.error("followable", "one or more robot names, not this one's", list(followable))
    wheelbases = p.numbers("followable_wheelbases", "the wheelbase (m) of each robot of "
                           "followable", POSITIVE)
    if len(wheelbases) != len(followable):
        raise p.error("followable_wheelbases", f"one per robot of followable "
                      f"({len(followable)})", list(wheelbases))
    follows = p.string(FOLLOWS, "the robot whose slot this follower holds; may be set while "
                       "running", followable[0], choices=followable, live=True)
    steps = p.integers("refollow.steps", "the steps at which follows changes, in order")
    robots = p.strings("refollow.robots", "follows from each step of refollow.steps", ())
    if list(steps) != sorted(steps):
        raise p.error("refollow.steps", "steps in order", list(steps))
    if len(robots) != len(steps) or any(r not in followable for r in robots):
        raise p.error("refollow.robots", f"one robot of followable per step of "
                      f"refollow.steps ({len(steps)})", list(robots))
    timeline: Timeline = tuple((step, {FOLLOWS: name})
                               for step, name in zip(steps, robots, strict=True))
    return follows, dict(zip(followable, wheelbases, strict=True)), timeline


def slot_columns() -> dict[str, str]:
    """The slot timeline's arrays (``events.*``) and the parameters they set."""
    return {"events.distances": DISTANCE, "events.bearings": BEARING}


def gain_columns(controller: ControllerSpec, laws: tuple[ControllerName, ...]
                 ) -> dict[str, str]:
    """The gain timeline's arrays (``retune.<gain>``, every gain of the laws it runs) and
    the parameters they set."""
    return {f"retune.{name}": GAINS_PREFIX + name for name in gain_union(controller, laws)}


def read_laws(p: Parameters, laws: tuple[ControllerName, ...], gains: Timeline) -> Timeline:
    """The law at each step of the ``gains`` timeline (``retune.laws``, one of ``laws``, the
    first the one it starts with; absent unless the follower switches law), as sets of
    ``controller`` where it changes."""
    steps = [step for step, _ in gains]
    switched = p.strings("retune.laws", "the law from each step of retune.steps", ())
    if not switched:
        return ()
    if len(switched) != len(steps) or any(law not in [n.value for n in laws]
                                          for law in switched):
        raise p.error("retune.laws", f"one of laws per step of retune.steps ({len(steps)})",
                      list(switched))
    before = [laws[0].value, *switched]
    return tuple((step, {CONTROLLER: law})
                 for step, law, previous in zip(steps, switched, before, strict=False)
                 if law != previous)


class LiveParameters:
    """The writable parameters of a running ``node`` (``ranges``: name -> range): a value
    set outside its range, or not a number, is refused with the reason; :meth:`apply_due`
    sets the ``timeline``'s values as they fall due."""

    def __init__(self, node: Node, ranges: Mapping[str, Range | tuple[str, ...]],
                 timeline: Timeline) -> None:
        self._node = node
        self._ranges = dict(ranges)
        self._pending = sorted(timeline, key=lambda change: change[0])
        node.add_on_set_parameters_callback(self._check)

    def apply_due(self, step: int) -> None:
        """Set the values of every timeline change due by ``step``, those of one step at
        once."""
        while self._pending and self._pending[0][0] <= step:
            due, values = self._pending.pop(0)
            while self._pending and self._pending[0][0] == due:
                values = values | self._pending.pop(0)[1]
            result = self._node.set_parameters_atomically([
                Parameter(name, value=value)  # type: ignore[no-untyped-call]
                for name, value in values.items()])
            if not result.successful:  # the scenario's values were checked: not expected
                self._node.get_logger().error(  # type: ignore[no-untyped-call]
                    f"the timeline's values were refused: {result.reason}")

    def _check(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            valid = self._ranges.get(parameter.name)
            if isinstance(valid, tuple) and parameter.value not in valid:
                return SetParametersResult(
                    successful=False, reason=f"{parameter.name}: one of {', '.join(valid)}, "
                                             f"not {parameter.value!r}")
            if isinstance(valid, Range) and checked_number(parameter.value, valid) is None:
                return SetParametersResult(
                    successful=False,
                    reason=f"{parameter.name}: {valid.describe(False)}, not "
                           f"{parameter.value!r}")
        return SetParametersResult(successful=True)


class LiveSlot:
    """The slot of a running controller ``node``: :meth:`at` a step, with its rates; an
    accepted change of the slot parameters starts a move at the step ``step_now`` says."""

    def __init__(self, node: Node, slot: Slot, limits: TransitionLimits, dt: float,
                 step_now: Callable[[], int]) -> None:
        self._node = node
        self._moving = MovingSlot(slot, limits, dt)
        self._step_now = step_now
        node.add_post_set_parameters_callback(self._changed)

    def at(self, step: int) -> Slot:
        """The slot at ``step``."""
        return self._moving.at(step)

    def _changed(self, parameters: Sequence[Parameter]) -> None:
        values = {p.name: float(p.value) for p in parameters if p.name in (DISTANCE, BEARING)}
        if not values:
            return
        target = self._moving.target
        slot = Slot(values.get(DISTANCE, float(target.distance)),
                    values.get(BEARING, float(target.bearing)))
        step = self._step_now()
        if any(p.name == FOLLOWS for p in parameters):
            self._moving.jump(step, slot)
        else:
            self._moving.change(step, slot)
        self._node.get_logger().info(  # type: ignore[no-untyped-call]
            f"slot {slot.distance:g} m at {math.degrees(float(slot.bearing)):g} deg from step "
            f"{step}")


class LiveGains:
    """The law and gains of a running controller ``node``: :attr:`controller` is the law
    named by its ``controller`` parameter with its gains from the ``gains.*`` parameters, as
    accepted last."""

    def __init__(self, node: Node, controller: ControllerSpec) -> None:
        self._node = node
        self.controller = controller
        node.add_post_set_parameters_callback(self._changed)

    def _changed(self, parameters: Sequence[Parameter]) -> None:
        if not any(p.name == CONTROLLER or p.name.startswith(GAINS_PREFIX)
                   for p in parameters):
            return
        law = ControllerName(self._node.get_parameter(CONTROLLER).value)
        gains_type = LAWS[law].gains_type
        values: dict[str, Any] = {
            f.name: float(self._node.get_parameter(GAINS_PREFIX + f.name).value)
            for f in dataclasses.fields(gains_type())}
        self.controller = dataclasses.replace(self.controller, name=law,
                                              gains=gains_type(**values))
        self._node.get_logger().info(  # type: ignore[no-untyped-call]
            f"{law.value} {self.controller.gains}")


class LiveFollows:
    """Whom a running controller ``node`` follows at each step: ``follows`` from step 0, the
    ``timeline``'s changes from their steps (known ahead, so a broadcast that comes before
    the node applies its step is taken from the right robot), and an accepted set of
    ``follows`` from the step ``step_now`` says."""

    def __init__(self, node: Node, follows: str, timeline: Timeline,
                 step_now: Callable[[], int]) -> None:
        self._node = node
        self._changes = [(0, follows), *((step, str(values[FOLLOWS]))
                                         for step, values in timeline if FOLLOWS in values)]
        self._step_now = step_now
        node.add_post_set_parameters_callback(self._changed)

    def at(self, step: int) -> str:
        """The robot followed at ``step``."""
        return max((change for change in self._changes if change[0] <= step),
                   key=lambda change: change[0])[1]

    def _changed(self, parameters: Sequence[Parameter]) -> None:
        for parameter in parameters:
            if parameter.name == FOLLOWS:
                step = self._step_now()
                self._changes = [c for c in self._changes if c[0] < step] + [
                    (step, str(parameter.value)),
                    *(c for c in self._changes if c[0] > step)]
                self._node.get_logger().info(  # type: ignore[no-untyped-call]
                    f"follows {parameter.value} from step {step}")
