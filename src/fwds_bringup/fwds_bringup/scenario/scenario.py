"""Scenario files: YAML describing robots, formation, controller, leader profile and timing.

A scenario is validated once, here, into typed library objects; an unknown key, a wrong type
or an impossible value raises :class:`ConfigError` naming the file, the field and what is
allowed. Layout (angles in degrees in the file, radians inside; SI units otherwise)::

    name: triangle_circle                  # optional, defaults to the file's stem
    description: free text                 # optional
    defaults:                              # optional, merged under every robot
      model: fwds                          # fwds | conventional
      wheelbase: 0.5                       # m, > 0 (rear axle to front point)
      wheel_radius: 0.05                   # m, > 0
      limits: {max_speed: 2.0, max_steer_rate: 2.0, max_steer_deg: 89, jam_angle_deg: 85}
    robots:                                # exactly one robot has no `follows`: the leader
      leader: {initial: {x: 0, y: 0, theta_deg: 0, phi_deg: 0}}
      follower1:
        initial: {x: -1.5, y: 0.5, theta_deg: -15, phi_deg: 45}
        follows: leader
        slot: {distance: 1.9, bearing_deg: -45}
        controller: {...}                  # optional, overrides the top-level controller
    shape: {kind: triangle, spacing: 1.9}  # instead of every follower's slot: the followers
                                           # take the shape's slots in the order listed
    leader_profile:                        # one segment or a list, driven in order
      - {kind: circle, speed: 1.0, radius: 5.0, turn: left}   # duration: s (not on the last)
    controller: {name: front_point, reference: feasible, gains: {k_x: 1.0, ...}}
    timing: {dt: 0.01, duration: 60, control_every: 1, divergence_distance: 50}
    realtime: {car_rate_hz: 100, controller_rate_hz: 50}
    convergence_threshold: 0.05            # m
    links: {posture: {delay: 0.1, loss: 0.05, ...}, command: {...}}   # scenario/links.py
    transition: {distance_rate: 0.5, bearing_rate_deg: 30}             # scenario/events.py
    events: [{t: 10, slot: {robot: follower1, distance: 3, bearing_deg: 0}},
             {t: 20, shape: {kind: column, spacing: 2}}, {t: 25, gains: {robot: f2, k_x: 2}}]

Segment kinds: ``constant`` (nu, omega), ``circle`` (speed, radius, turn: left|right),
``straight`` (speed), ``figure_eight`` (speed, period). Shapes (:mod:`fwds_kinematics.shapes`):
line, column, v, triangle, diamond, ring, grid; ``spacing`` (m) defaults to
:data:`SHAPE_SPACING_IN_WHEELBASES` of the longest robot.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from fwds_bringup.scenario.events import Event, parse_events, read_slot
from fwds_bringup.scenario.links import parse_links
from fwds_bringup.scenario.safety import inline_maps, parse_obstacles, parse_safety
from fwds_bringup.scenario.schema import Section
from fwds_kinematics.batch import Formation, InitialState, LeaderSpec, Timing
from fwds_kinematics.chains import ChainError, chain_slots, follower_sources
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import (
    Circle,
    ConstantInputs,
    FigureEight,
    Profile,
    Segment,
    Straight,
    Turn,
)
from fwds_kinematics.link import Links
from fwds_kinematics.reference import ReferenceKind
from fwds_kinematics.reshape import TransitionLimits
from fwds_kinematics.shapes import Shape, shape_points
from fwds_kinematics.state import Limits, ModelKind, Posture, RobotParams
from fwds_sim.wire.contract import ROS_NAME
from fwds_sim.wire.origin import DEFAULT_CONFLICT_POLICY, ConflictPolicy


@dataclass(frozen=True)
class Rates:
    """Wall-clock rates (Hz) for realtime runs over DDS."""

    car_hz: float
    controller_hz: float


@dataclass(frozen=True)
class Scenario:
    """A validated scenario and the text it came from."""

    name: str
    description: str
    formation: Formation
    initial: InitialState
    timing: Timing
    rates: Rates
    convergence_threshold: float
    source: str
    text: str
    links: Links
    """The followers' leader-posture and command links (perfect unless ``links:`` says)."""
    events: tuple[Event, ...]
    """The ``events:`` timeline, resolved (its slot plans are the formation's)."""
    transition: TransitionLimits
    """How fast a slot moves to a new value (``transition:``, defaulted from the robots)."""
    leader_conflict: ConflictPolicy = DEFAULT_CONFLICT_POLICY
    """What followers do while the leader posture has a publisher besides the leader's
    driver (over DDS; docs/security.md)."""

    def with_controller(self, controller: ControllerSpec, follower: str | None = None
                        ) -> Scenario:
        """The same scenario with ``follower`` (default: every follower) on ``controller``."""
        document = yaml.safe_load(self.text)
        if follower is None:
            every_follower_on(document, controller_document(controller))
        else:
            document["robots"][follower]["controller"] = controller_document(controller)
        return self._rewritten(document)

    def with_duration(self, duration: float) -> Scenario:
        """The same scenario run for ``duration`` (s), without the events after its end."""
        document = yaml.safe_load(self.text)
        document["timing"]["duration"] = duration
        if "events" in document:
            document["events"] = [event for event in document["events"]
                                  if event["t"] <= duration]
        return self._rewritten(document)

    def _rewritten(self, document: dict[str, Any]) -> Scenario:
        """The scenario of the edited ``document``, validated again from its text: bags carry
        the text as the record of what ran, so it and the scenario cannot drift apart
        (comments are not kept)."""
        return parse_scenario(yaml.safe_dump(document, sort_keys=False), self.source, self.name)


def default_controller(name: ControllerName) -> ControllerSpec:
    """The law ``name`` at its default gains, on its own reference (what ``--controller``
    gives)."""
    law = LAWS[name]
    return ControllerSpec(name, law.gains_type(), law.default_reference)


def every_follower_on(document: dict[str, Any], controller: dict[str, Any]) -> None:
    """Put every follower of scenario ``document`` on ``controller`` (a ``controller:``
    section), dropping the robots' own."""
    for robot in document["robots"].values():
        robot.pop("controller", None)
    document["controller"] = controller


def gains_of(spec: ControllerSpec) -> dict[str, float]:
    """``spec``'s gains by name, in the law's order."""
    return {f.name: float(getattr(spec.gains, f.name)) for f in dataclasses.fields(spec.gains)}


def controller_document(spec: ControllerSpec) -> dict[str, Any]:
    """``spec`` as a scenario file writes a controller."""
    return {"name": spec.name.value, "reference": spec.reference.value,
            "gains": gains_of(spec)}


def load_scenario(path: Path) -> Scenario:
    """Read and validate a scenario file."""
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(source, "(file)", "a readable YAML file", error.strerror) from error
    return parse_scenario(text, source, default_name=path.stem)


SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""PyYAML's safe loader, libyaml's where PyYAML has it (several times faster: a sweep reads a
scenario per case)."""


def parse_scenario(text: str, source: str, default_name: str = "scenario") -> Scenario:
    """Validate scenario YAML ``text``; ``source`` names it in errors."""
    try:
        document = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as error:
        raise ConfigError(source, "(document)", "valid YAML", str(error)) from error
    if inline_maps(document, source):  # the text records what ran, maps and all
        text = yaml.safe_dump(document, sort_keys=False)
    root = Section(source, "", document)
    name = root.string("name", default_name)
    if not ROS_NAME.match(name):
        raise root.error("name", "letters, digits and underscores, starting with a letter", name)
    description = root.string("description", "")
    defaults_section = root.section("defaults", {})
    defaults = _robot_params(defaults_section, BUILTIN_ROBOT)
    defaults_section.close()
    controller = _controller(root.section("controller"))
    shape = root.section("shape") if root.has("shape") else None
    leader, followers = _robots(root.section("robots"), defaults, controller,
                                shaped=shape is not None)
    # A shape's spacing, unless it names one; a shape event's too, unless it names one.
    spacing = _spacing_default(leader[1], tuple(spec for spec, _ in followers))
    if shape is not None:
        followers, spacing = _shaped(shape, leader[0], followers, spacing)
    profile_sections = root.sections("leader_profile")
    profile = Profile(tuple(_segment(s, last=i == len(profile_sections) - 1)
                            for i, s in enumerate(profile_sections)))
    timing = _timing(root.section("timing"))
    specs = tuple(spec for spec, _ in followers)
    timeline = parse_events(root, leader[0], specs, timing, spacing,
                            lambda section: _segment(section, last=True), _controller)
    for step, segment in timeline.segments:
        profile = _switched(profile, step * timing.dt, segment)
    rates_section = root.section("realtime", {})
    rates = Rates(rates_section.number("car_rate_hz", 100.0, positive=True),
                  rates_section.number("controller_rate_hz", 50.0, positive=True))
    rates_section.close()
    threshold = root.number("convergence_threshold", 0.05, positive=True)
    links = parse_links(root.section("links", {}), [spec.name for spec, _ in followers])
    leader_conflict = ConflictPolicy(root.string("leader_conflict", DEFAULT_CONFLICT_POLICY.value,
                                                 choices=tuple(p.value for p in ConflictPolicy)))
    obstacles = parse_obstacles(root)
    safety = parse_safety(root, [leader[1], *(spec.robot for spec in specs)])
    root.close()
    for i, spec in enumerate(specs):
        if timeline.refollows and timeline.refollows[i] and spec.name in links.impaired_postures:
            raise root.error("events", "follows events only for followers whose posture link "
                             "is perfect (a link node carries one robot's broadcast)", spec.name)
    leader_name, leader_robot, leader_initial = leader
    formation = Formation(LeaderSpec(leader_name, leader_robot, profile), specs,
                          timeline.plans, timeline.retunes, timeline.refollows, safety,
                          obstacles)
    initial = InitialState(leader_initial, tuple(posture for _, posture in followers))
    return Scenario(name, description, formation, initial, timing, rates, threshold, source,
                    text, links, timeline.events, timeline.limits, leader_conflict)


BUILTIN_ROBOT = RobotParams(ModelKind.FWDS, wheelbase=0.5, wheel_radius=0.05, limits=Limits())
"""What a robot is when neither it nor ``defaults`` says otherwise."""

MODEL_NAMES = tuple(kind.value for kind in ModelKind)


def _robot_params(section: Section, fallback: RobotParams) -> RobotParams:
    """Model, wheelbase, wheel radius and limits; missing values come from ``fallback``."""
    model = ModelKind(section.string("model", fallback.model.value, choices=MODEL_NAMES))
    wheelbase = section.number("wheelbase", fallback.wheelbase, positive=True)
    wheel_radius = section.number("wheel_radius", fallback.wheel_radius, positive=True)
    old = fallback.limits
    limits_section = section.section("limits", {})
    limits = Limits(
        max_speed=limits_section.number("max_speed", old.max_speed, positive=True),
        max_steer_rate=limits_section.number("max_steer_rate", old.max_steer_rate,
                                             positive=True),
        max_steer=math.radians(limits_section.number(
            "max_steer_deg", math.degrees(old.max_steer), positive=True, maximum=90.0)),
        jam_angle=math.radians(limits_section.number(
            "jam_angle_deg", math.degrees(old.jam_angle), positive=True, maximum=90.0)),
    )
    limits_section.close()
    return RobotParams(model, wheelbase, wheel_radius, limits)


def _posture(section: Section) -> Posture:
    posture = Posture.of(section.number("x"), section.number("y"),
                         math.radians(section.number("theta_deg")),
                         math.radians(section.number("phi_deg", minimum=-90.0, maximum=90.0)))
    section.close()
    return posture


SHAPE_SPACING_IN_WHEELBASES = 3.0
"""A shape's default spacing, in wheelbases of the longest robot (as ``fwds scenario new``)."""
SHAPE_NAMES = tuple(shape.value for shape in Shape)


def _slot(section: Section) -> Slot:
    slot = read_slot(section)
    section.close()
    return slot


def _spacing_default(leader: RobotParams, followers: tuple[FollowerSpec, ...]) -> float:
    """A shape's spacing unless it names one (m): see :data:`SHAPE_SPACING_IN_WHEELBASES`."""
    return SHAPE_SPACING_IN_WHEELBASES * max(
        [leader.wheelbase, *(spec.robot.wheelbase for spec in followers)])


def _shaped(shape: Section, leader: str, followers: list[tuple[FollowerSpec, Posture]],
            spacing_default: float) -> tuple[list[tuple[FollowerSpec, Posture]], float]:
    """The followers placed in the ``shape:`` section's points, in the order listed, each
    slot behind the robot it follows (:func:`chain_slots`), and the shape's spacing (m)."""
    kind = Shape(shape.string("kind", choices=SHAPE_NAMES))
    spacing = shape.number("spacing", spacing_default, positive=True)
    shape.close()
    slots = chain_slots(shape_points(kind, len(followers), spacing),
                        follower_sources(leader, [spec for spec, _ in followers]))
    return [(dataclasses.replace(spec, slot=slot), posture)
            for (spec, posture), slot in zip(followers, slots, strict=True)], spacing


def _robots(
    robots: Section, defaults: RobotParams, controller: ControllerSpec, *, shaped: bool
) -> tuple[tuple[str, RobotParams, Posture], list[tuple[FollowerSpec, Posture]]]:
    """The leader and the followers; with ``shaped``, the followers give no slot (the
    scenario's shape places them: their slots are placeholders until then)."""
    names = robots.keys()
    leaders = [n for n in names if not robots.section(n).has("follows")]
    if len(leaders) != 1:
        raise robots.error("(leader)", "exactly one robot without `follows` (the leader)",
                           leaders)
    leader_name = leaders[0]
    leader: tuple[str, RobotParams, Posture] | None = None
    followers = []
    for name in names:
        section = robots.section(name)
        if not ROS_NAME.match(name):
            raise robots.error(name, "a robot name of letters, digits and underscores, "
                               "starting with a letter", name)
        params = _robot_params(section, defaults)
        posture = _posture(section.section("initial"))
        if name == leader_name:
            leader = (name, params, posture)
        else:
            follows = section.string("follows", choices=tuple(n for n in names if n != name))
            if shaped and section.has("slot"):
                raise section.error("slot", "no slot: the scenario's `shape:` places every "
                                    "follower", "a slot")
            slot = Slot(0.0, 0.0) if shaped else _slot(section.section("slot"))
            own = _controller(section.section("controller")) if section.has(
                "controller") else controller
            followers.append((FollowerSpec(name, params, slot, own, follows), posture))
        section.close()
    if not followers:
        raise robots.error("(followers)", "at least one robot with `follows`", names)
    assert leader is not None
    try:
        follower_sources(leader_name, [spec for spec, _ in followers])
    except ChainError as error:
        raise robots.section(error.follower).error(
            "follows", "a robot whose chain of follows reaches the leader", str(error)
        ) from error
    return leader, followers


CONTROLLER_NAMES = tuple(name.value for name in ControllerName)
REFERENCE_NAMES = tuple(kind.value for kind in ReferenceKind)


def _controller(section: Section, current: ControllerSpec | None = None) -> ControllerSpec:
    """A ``controller:`` section (``name``, ``reference``, ``gains``); with ``current``, a
    follower's new controller (a ``controller`` event): its reference stays, and the gains
    not given are ``current``'s if the law stays, else the law's defaults."""
    name = ControllerName(section.string("name", choices=CONTROLLER_NAMES))
    law = LAWS[name]
    if current is None:
        reference = ReferenceKind(section.string("reference", law.default_reference.value,
                                                 choices=REFERENCE_NAMES))
    else:
        reference = ReferenceKind(section.string("reference", current.reference.value,
                                                 choices=(current.reference.value,)))
    defaults = (current.gains if current is not None and current.name is name
                else law.gains_type())
    gains_section = section.section("gains", {})
    values: dict[str, Any] = {
        field.name: gains_section.number(field.name, getattr(defaults, field.name),
                                         positive=True)
        for field in dataclasses.fields(defaults)
    }
    gains_section.close()
    section.close()
    return ControllerSpec(name, law.gains_type(**values), reference)


SEGMENT_KINDS = ("constant", "circle", "straight", "figure_eight")


def _segment(section: Section, *, last: bool) -> Segment:
    kind = section.string("kind", choices=SEGMENT_KINDS)
    if last:
        if section.has("duration"):
            raise section.error("duration", "no duration on the last segment (it lasts until "
                                "the run ends)", section.number("duration"))
        duration = math.inf
    else:
        duration = section.number("duration", positive=True)
    segment: Segment
    if kind == "constant":
        segment = ConstantInputs(section.number("nu"), section.number("omega"), duration)
    elif kind == "circle":
        turn = Turn(section.string("turn", Turn.LEFT.value,
                                   choices=tuple(t.value for t in Turn)))
        segment = Circle(section.number("speed"), section.number("radius", positive=True), turn,
                         duration)
    elif kind == "straight":
        segment = Straight(section.number("speed"), duration)
    else:
        segment = FigureEight(section.number("speed"), section.number("period", positive=True),
                              duration)
    section.close()
    return segment


def _switched(profile: Profile, at: float, segment: Segment) -> Profile:
    """``profile`` up to time ``at`` (s), then ``segment`` to the end."""
    kept: list[Segment] = []
    start = 0.0
    for driven in profile.segments:
        if start + driven.duration < at:
            kept.append(driven)
            start += driven.duration
            continue
        if at > start:
            kept.append(dataclasses.replace(driven, duration=at - start))
        break
    return Profile((*kept, segment))


def _timing(section: Section) -> Timing:
    dt = section.number("dt", positive=True, maximum=1.0)
    duration = section.number("duration", positive=True)
    if duration < dt:
        raise section.error("duration", f"at least one step (>= dt = {dt:g} s)", duration)
    timing = Timing(dt, duration, section.integer("control_every", 1, minimum=1),
                    section.number("divergence_distance", 50.0, positive=True))
    section.close()
    return timing
