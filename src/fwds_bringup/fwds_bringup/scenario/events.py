"""A scenario's ``events:`` timeline and ``transition:`` limits, validated and resolved into
each follower's slot plan (:class:`fwds_kinematics.reshape.SlotPlan`) and gain changes, and the
leader's new segments.

Layout (angles in degrees in the file)::

    transition: {distance_rate: 0.5, bearing_rate_deg: 30}   # optional (defaults below)
    events:                                                   # in time order
      - {t: 10.0, slot: {robot: follower1, distance: 3.0, bearing_deg: 0}}
      - {t: 20.0, shape: {kind: column, spacing: 2.0}}
      - {t: 25.0, gains: {robot: follower2, k_x: 2.0}}
      - {t: 26.0, controller: {robot: follower1, name: backstepping, gains: {k1: 2.0}}}
      - {t: 28.0, follows: {robot: follower3, follows: follower1}}
      - {t: 30.0, leader_profile: {kind: circle, speed: 1.0, radius: 8.0}}

An event takes effect at the first step at or after its time ``t`` (s): a ``slot`` event moves
one follower's slot; a ``shape`` event gives every follower a point of the shape, assigned by
least total travel from where the followers' points are then
(:func:`fwds_kinematics.reshape.least_travel`), each as a slot behind the robot it follows
(:func:`fwds_kinematics.chains.chain_slots`). Each slot then moves there within the
transition limits. A ``follows`` event has a follower follow another robot from its step on
(refused if that makes a cycle) and keeps its place: its slot jumps to the one behind the new
robot that puts it on the same point, so its target does not. A ``gains`` event sets some of one
follower's gains (its law's, by name, each > 0; the others keep their values) from its step
on (:mod:`fwds_kinematics.retune`). A ``leader_profile`` event ends the leader's segment then
driven at its step and starts the segment it gives (as a ``leader_profile`` entry without a
duration), which lasts until the next such event or the end; it touches every follower. A
``controller`` event switches one follower's law (``name``, and ``gains`` by name: those not
given are the law's defaults, or the gains it has if it keeps its law) from its step on; the
reference it tracks stays.

The transition's defaults: a slot's distance changes at :data:`DEFAULT_RATE_SHARE` of the
slowest follower's top speed, and its bearing so that the farthest slot of the run sweeps
sideways no faster.
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_bringup.scenario.schema import Section
from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.batch import Timing
from fwds_kinematics.chains import (
    ChainError,
    FollowChange,
    chain_points,
    chain_slots,
    check_followable,
    sources_of,
)
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import Segment
from fwds_kinematics.reshape import (
    MovingSlot,
    SlotChange,
    SlotPlan,
    TransitionLimits,
    least_travel,
)
from fwds_kinematics.retune import ControllerChange
from fwds_kinematics.shapes import Shape, extent, point_slot, shape_points

DEFAULT_RATE_SHARE = 0.2
"""A transition's default distance rate, as a share of the slowest follower's top speed."""
STEP_TOLERANCE = 1e-9
"""An event within this many steps after a step takes effect at that step (rounding of t)."""


class EventKind(enum.Enum):
    """What an event changes."""

    SLOT = "slot"
    SHAPE = "shape"
    GAINS = "gains"
    CONTROLLER = "controller"
    FOLLOWS = "follows"
    LEADER_PROFILE = "leader_profile"


EVENT_KINDS = tuple(kind.value for kind in EventKind)


@dataclass(frozen=True)
class Event:
    """One event as the scenario states it: its time (s), the step it takes effect at, its
    kind, and the followers whose slots it sets, each with its new slot."""

    t: float
    step: int
    kind: EventKind
    slots: tuple[tuple[str, Slot], ...]
    """Each follower's new slot (none for a gains or controller event)."""
    followers: tuple[str, ...]
    """The followers the event touches."""


@dataclass(frozen=True)
class _Stated:
    """An event as parsed, before shapes are assigned."""

    t: float
    step: int
    kind: EventKind
    section: Section
    slot: tuple[str, Slot] | None = None
    shape: tuple[Shape, float] | None = None
    controller: tuple[str, ControllerSpec] | None = None
    follows: tuple[str, str] | None = None
    segment: Segment | None = None


def read_slot(section: Section) -> Slot:
    """A slot's ``distance`` (m, > 0) and ``bearing_deg`` (deg, [-180, 180]) in ``section``
    (which the caller closes): a follower's ``slot:`` and a slot event's."""
    return Slot(section.number("distance", positive=True),
                math.radians(section.number("bearing_deg", minimum=-180.0, maximum=180.0)))


def event_step(t: float, dt: float) -> int:
    """The first step (of ``dt`` s) at or after time ``t`` (s)."""
    return max(0, math.ceil(t / dt - STEP_TOLERANCE))


@dataclass(frozen=True)
class Timeline:
    """A scenario's events (resolved, in time order), one slot plan per follower (None where
    no event touches it; no plans at all without events), and the transition limits (which a
    slot set while a run goes on keeps to as well)."""

    events: tuple[Event, ...]
    plans: tuple[SlotPlan | None, ...]
    limits: TransitionLimits
    retunes: tuple[tuple[ControllerChange, ...], ...]
    """One per follower (none at all without a gains or controller event): its changes."""
    refollows: tuple[tuple[FollowChange, ...], ...]
    """One per follower (none at all without a follows event): whom it follows from when."""
    segments: tuple[tuple[int, Segment], ...]
    """The leader's new segments, each with the step it starts at."""


def parse_events(root: Section, leader: str, followers: tuple[FollowerSpec, ...],
                 timing: Timing, default_spacing: float,
                 segment: Callable[[Section], Segment],
                 controller: Callable[[Section, ControllerSpec], ControllerSpec]) -> Timeline:
    """The ``events:`` and ``transition:`` of the scenario ``root`` (whose leader is named
    ``leader``); ``segment`` reads a leader-profile segment that lasts to the end,
    ``controller`` a follower's new controller from its current one."""
    sections = [Section(root.source, f"events[{i}]", item)
                for i, item in enumerate(root.sequence("events", []))]
    now = _Now({f.name: f.controller for f in followers},
               {f.name: f.follows or leader for f in followers}, segment, controller,
               {f.name: {f.follows or leader} for f in followers})
    stated = [_stated(section, leader, followers, timing, default_spacing, now)
              for section in sections]
    for before, after in itertools.pairwise(stated):
        if after.t < before.t:
            raise after.section.error("t", f"a time at or after the event before it "
                                      f"({before.t:g} s): events in time order", after.t)
    limits = _limits(root.section("transition", {}), followers, stated)
    if not stated:
        return Timeline((), (), limits, (), (), ())
    moving = {f.name: MovingSlot(f.slot, limits, timing.dt) for f in followers}
    changes: dict[str, list[SlotChange]] = {f.name: [] for f in followers}
    retunes: dict[str, list[ControllerChange]] = {f.name: [] for f in followers}
    refollows: dict[str, list[FollowChange]] = {f.name: [] for f in followers}
    follows = {f.name: f.follows or leader for f in followers}
    events = []
    segments = []
    everyone = tuple(f.name for f in followers)
    for event in stated:
        if event.segment is not None:
            segments.append((event.step, event.segment))
            events.append(Event(event.t, event.step, event.kind, (), everyone))
            continue
        if event.controller is not None:
            name, spec = event.controller
            retunes[name].append(ControllerChange(event.step, spec))
            events.append(Event(event.t, event.step, event.kind, (), (name,)))
            continue
        if event.follows is not None:
            name, followed = event.follows
            slot = _reanchored(event.step, name, followed, leader, moving, follows)
            follows[name] = followed
            refollows[name].append(FollowChange(event.step, followed))
            moving[name].jump(event.step, slot)
            changes[name].append(SlotChange(event.step, slot, jump=True))
            events.append(Event(event.t, event.step, event.kind, ((name, slot),), (name,)))
            continue
        slots = ([event.slot] if event.slot is not None
                 else _assigned(event, leader, moving, follows))
        for name, slot in slots:
            moving[name].change(event.step, slot)
            changes[name].append(SlotChange(event.step, slot))
        events.append(Event(event.t, event.step, event.kind, tuple(slots),
                            tuple(name for name, _ in slots)))
    plans = tuple(SlotPlan(tuple(changes[f.name]), limits) if changes[f.name] else None
                  for f in followers)
    retuned = (tuple(tuple(retunes[f.name]) for f in followers)
               if any(retunes.values()) else ())
    refollowed = (tuple(tuple(refollows[f.name]) for f in followers)
                  if any(refollows.values()) else ())
    return Timeline(tuple(events), plans if any(p is not None for p in plans) else (), limits,
                    retuned, refollowed, tuple(segments))


@dataclass
class _Now:
    """While the events are read in time order: each follower's controller and whom it
    follows so far, the readers of a segment and of a controller section, and whom each
    follower has followed so far."""

    controllers: dict[str, ControllerSpec]
    follows: dict[str, str]
    segment: Callable[[Section], Segment]
    controller: Callable[[Section, ControllerSpec], ControllerSpec]
    followable: dict[str, set[str]]
    """Every robot each follower has followed so far (what its node may be set to follow)."""


def _stated(section: Section, leader: str, followers: tuple[FollowerSpec, ...],
            timing: Timing, default_spacing: float, now: _Now) -> _Stated:
    """One event as stated; ``now`` is updated by a gains, controller or follows event."""
    t = section.number("t", minimum=0.0, maximum=timing.duration)
    kinds = [kind for kind in EventKind if section.has(kind.value)]
    if len(kinds) != 1:
        raise section.error("(kind)", f"exactly one of {', '.join(EVENT_KINDS)}",
                            [kind.value for kind in kinds] or "none")
    kind, step = kinds[0], event_step(t, timing.dt)
    body = section.section(kind.value)
    names = tuple(f.name for f in followers)
    if kind is EventKind.LEADER_PROFILE:
        new = now.segment(body)
        section.close()
        return _Stated(t, step, kind, section, segment=new)
    if kind is EventKind.GAINS:
        robot = body.string("robot", choices=names)
        current = now.controllers[robot]
        changed: dict[str, Any] = {
            field.name: body.number(field.name, getattr(current.gains, field.name),
                                    positive=True)
                   for field in dataclasses.fields(current.gains)}
        body.close()
        section.close()
        now.controllers[robot] = dataclasses.replace(
            current, gains=dataclasses.replace(current.gains, **changed))
        return _Stated(t, step, kind, section, controller=(robot, now.controllers[robot]))
    if kind is EventKind.CONTROLLER:
        robot = body.string("robot", choices=names)
        now.controllers[robot] = now.controller(body, now.controllers[robot])
        section.close()
        return _Stated(t, step, kind, section, controller=(robot, now.controllers[robot]))
    if kind is EventKind.FOLLOWS:
        robot = body.string("robot", choices=names)
        followed = body.string("follows", choices=tuple(
            n for n in (leader, *names) if n != robot))
        body.close()
        section.close()
        after = now.follows | {robot: followed}
        try:
            sources_of(leader, names, [after[n] for n in names])
        except ChainError as error:
            raise body.error("follows", "a robot whose chain of follows reaches the leader",
                             str(error)) from error
        try:
            check_followable(now.followable | {robot: now.followable[robot] | {followed}})
        except ChainError as error:
            raise body.error("follows", "a robot that does not follow this one at any time "
                             "of the run (so that no set of follows while running can close "
                             "a cycle)", str(error)) from error
        now.follows[robot] = followed
        now.followable[robot].add(followed)
        return _Stated(t, step, kind, section, follows=(robot, followed))
    if kind is EventKind.SLOT:
        robot = body.string("robot", choices=names)
        slot = read_slot(body)
        body.close()
        section.close()
        return _Stated(t, step, kind, section, slot=(robot, slot))
    shape = Shape(body.string("kind", choices=tuple(s.value for s in Shape)))
    spacing = body.number("spacing", default_spacing, positive=True)
    body.close()
    section.close()
    return _Stated(t, step, kind, section, shape=(shape, spacing))


def _points(step: int, leader: str, moving: dict[str, MovingSlot], follows: dict[str, str]
            ) -> tuple[FloatArray, tuple[int, ...]]:
    """Where each follower's slot puts it at ``step`` in the leader's frame, and the
    followers' sources (:mod:`fwds_kinematics.chains`)."""
    names = list(moving)
    sources = sources_of(leader, names, [follows[n] for n in names])
    return chain_points([moving[n].at(step) for n in names], sources), sources


def _assigned(event: _Stated, leader: str, moving: dict[str, MovingSlot],
              follows: dict[str, str]) -> list[tuple[str, Slot]]:
    """A shape event's slots: the shape's points, assigned by least travel from where the
    followers' points are at the event's step, each behind the robot it follows."""
    assert event.shape is not None
    shape, spacing = event.shape
    names = list(moving)
    goals = shape_points(shape, len(names), spacing)
    here, sources = _points(event.step, leader, moving, follows)
    slots = chain_slots(goals[least_travel(here, goals)], sources)
    return list(zip(names, slots, strict=True))


def _reanchored(step: int, name: str, followed: str, leader: str,
                moving: dict[str, MovingSlot], follows: dict[str, str]) -> Slot:
    """The slot behind ``followed`` that keeps follower ``name`` on its point at ``step``."""
    here, _ = _points(step, leader, moving, follows)
    names = list(moving)
    base = np.zeros(2) if followed == leader else here[names.index(followed)]
    x, y = here[names.index(name)] - base
    return point_slot(float(x), float(y))


def _limits(section: Section, followers: tuple[FollowerSpec, ...],
            stated: list[_Stated]) -> TransitionLimits:
    """The ``transition:`` limits, defaulted from the robots (see the module)."""
    distance_default = DEFAULT_RATE_SHARE * min(f.robot.limits.max_speed for f in followers)
    distance_rate = section.number("distance_rate", distance_default, positive=True)
    farthest = max([float(f.slot.distance) for f in followers]
                   + [float(e.slot[1].distance) for e in stated if e.slot is not None]
                   + [extent(shape_points(e.shape[0], len(followers), e.shape[1]))
                      for e in stated if e.shape is not None])
    bearing_rate = math.radians(section.number(
        "bearing_rate_deg", math.degrees(distance_rate / farthest), positive=True))
    section.close()
    return TransitionLimits(distance_rate, bearing_rate)
