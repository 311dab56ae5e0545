"""A scenario's events and transition limits (scenario/events.py): resolved into each
follower's slot plan, and refused naming the field when wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from fwds_bringup.scenario.events import EventKind, event_step
from fwds_bringup.scenario.scenario import load_scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.controllers import BacksteppingGains, ControllerName, FrontPointGains
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import Circle
from fwds_kinematics.reshape import SlotChange
from fwds_kinematics.shapes import Shape, shape_points, slot_point

DOCUMENT = {
    "robots": {
        "lead": {"initial": {"x": 0.0, "y": 0.0, "theta_deg": 0.0, "phi_deg": 0.0}},
        "f1": {"follows": "lead", "initial": {"x": -1.0, "y": 1.0, "theta_deg": 0.0,
                                              "phi_deg": 0.0}},
        "f2": {"follows": "lead", "initial": {"x": -1.0, "y": -1.0, "theta_deg": 0.0,
                                              "phi_deg": 0.0}},
    },
    "defaults": {"limits": {"max_speed": 2.5}},
    "shape": {"kind": "triangle", "spacing": 2.0},
    "leader_profile": {"kind": "straight", "speed": 1.0},
    "controller": {"name": "front_point"},
    "timing": {"dt": 0.01, "duration": 30.0},
}


def _scenario(events: object, transition: object = None) -> str:
    document = yaml.safe_load(yaml.safe_dump(DOCUMENT))
    document["events"] = events
    if transition is not None:
        document["transition"] = transition
    return yaml.safe_dump(document)


def _error(events: object, transition: object = None) -> ConfigError:
    with pytest.raises(ConfigError) as caught:
        parse_scenario(_scenario(events, transition), "events.yaml")
    return caught.value


def test_a_slot_event_plans_one_followers_slot_from_its_step() -> None:
    scenario = parse_scenario(_scenario([
        {"t": 5.003, "slot": {"robot": "f2", "distance": 3.0, "bearing_deg": 10.0}}]), "s.yaml")
    (event,) = scenario.events
    assert (event.kind, event.step, event.followers) == (EventKind.SLOT, 501, ("f2",))
    plans = scenario.formation.plans
    assert plans[0] is None and plans[1] is not None
    assert plans[1].changes == (SlotChange(501, Slot(3.0, math.radians(10.0))),)


def test_a_shape_event_gives_every_follower_the_slot_nearest_it() -> None:
    # A line abreast: f1 (triangle's left) takes the left place, f2 the right.
    scenario = parse_scenario(_scenario([{"t": 2.0, "shape": {"kind": "line"}}]), "s.yaml")
    (event,) = scenario.events
    assert event.kind is EventKind.SHAPE and event.followers == ("f1", "f2")
    line = shape_points(Shape.LINE, 2, 2.0)
    for (_, slot), point in zip(event.slots, line, strict=True):
        assert slot_point(slot) == pytest.approx(tuple(point))
    # Swapped, they stay on their own sides: the least travel, not the order.
    swapped = parse_scenario(_scenario([{"t": 1.0, "slot": {"robot": "f1", "distance": 2.0,
                                                            "bearing_deg": 60.0}},
                                        {"t": 9.0, "slot": {"robot": "f2", "distance": 2.0,
                                                            "bearing_deg": -60.0}},
                                        {"t": 20.0, "shape": {"kind": "line"}}]), "s.yaml")
    _, _, shape = swapped.events
    assert [slot_point(slot)[1] < 0 for _, slot in shape.slots] == [True, False]


def _chained(events: list[object]) -> str:
    document = yaml.safe_load(_scenario(events))
    document["robots"]["f3"] = {"follows": "f1", "initial": {"x": -3.0, "y": 1.0,
                                                            "theta_deg": 0.0, "phi_deg": 0.0}}
    document["shape"]["kind"] = "column"
    return yaml.safe_dump(document)


def test_a_shape_places_a_chained_follower_behind_the_robot_it_follows() -> None:
    scenario = parse_scenario(_chained([]), "s.yaml")
    f1, _, f3 = scenario.formation.followers
    assert f3.follows == "f1"
    column = shape_points(Shape.COLUMN, 3, 2.0)
    assert slot_point(f1.slot) == pytest.approx(tuple(column[0]))
    assert slot_point(f3.slot) == pytest.approx(tuple(column[2] - column[0]))


def test_a_follows_event_re_anchors_the_follower_on_the_point_it_holds() -> None:
    scenario = parse_scenario(_chained([{"t": 4.0, "follows": {"robot": "f3",
                                                               "follows": "f2"}}]), "s.yaml")
    (event,) = scenario.events
    assert (event.kind, event.followers) == (EventKind.FOLLOWS, ("f3",))
    assert scenario.formation.refollows[2][0].follows == "f2"
    column = shape_points(Shape.COLUMN, 3, 2.0)
    (change,) = scenario.formation.plans[2].changes  # type: ignore[union-attr]
    assert change.jump and slot_point(change.slot) == pytest.approx(
        tuple(column[2] - column[1]))


def test_a_shape_event_on_a_chain_gives_each_point_behind_its_followed_robot() -> None:
    scenario = parse_scenario(_chained([{"t": 2.0, "shape": {"kind": "line"}}]), "s.yaml")
    (event,) = scenario.events
    slots = dict(event.slots)
    line = shape_points(Shape.LINE, 3, 2.0)
    points = {"f1": np.array(slot_point(slots["f1"])), "f2": np.array(slot_point(slots["f2"]))}
    points["f3"] = points["f1"] + slot_point(slots["f3"])
    assert sorted(map(tuple, np.round(list(points.values()), 9))) == sorted(
        map(tuple, np.round(line, 9)))


@pytest.mark.parametrize(("follows", "at"), [("ghost", "robots.f3.follows"),
                                             ("f3", "robots.f3.follows")])
def test_a_follower_that_follows_no_robot_or_itself_is_refused_naming_it(
        follows: str, at: str) -> None:
    document = yaml.safe_load(_chained([]))
    document["robots"]["f3"]["follows"] = follows
    with pytest.raises(ConfigError) as caught:
        parse_scenario(yaml.safe_dump(document), "s.yaml")
    assert caught.value.field == at
    assert caught.value.allowed.startswith("one of ") and set(
        caught.value.allowed.removeprefix("one of ").split(", ")) == {"lead", "f1", "f2"}


def test_a_cycle_in_follows_is_refused_naming_a_robot_in_it() -> None:
    document = yaml.safe_load(_chained([]))
    document["robots"]["f1"]["follows"] = "f3"
    with pytest.raises(ConfigError) as caught:
        parse_scenario(yaml.safe_dump(document), "s.yaml")
    assert caught.value.field == "robots.f1.follows"
    assert "f1 -> f3 -> f1" in str(caught.value)


def test_transition_limits_default_to_a_share_of_the_slowest_top_speed() -> None:
    scenario = parse_scenario(_scenario([{"t": 2.0, "slot": {"robot": "f1", "distance": 4.0,
                                                             "bearing_deg": 0.0}}]), "s.yaml")
    plan = scenario.formation.plans[0]
    assert plan is not None
    assert plan.limits.distance_rate == pytest.approx(0.2 * 2.5)
    assert plan.limits.bearing_rate == pytest.approx(0.2 * 2.5 / 4.0)
    given = parse_scenario(_scenario([{"t": 2.0, "shape": {"kind": "v"}}],
                                     {"distance_rate": 0.3, "bearing_rate_deg": 12.0}), "s.yaml")
    limits = given.formation.plans[0].limits  # type: ignore[union-attr]
    assert (limits.distance_rate, limits.bearing_rate) == (0.3, pytest.approx(math.radians(12)))


def test_without_events_there_are_no_plans() -> None:
    scenario = parse_scenario(_scenario([]), "s.yaml")
    assert scenario.events == () and scenario.formation.plans == ()


@pytest.mark.parametrize(("events", "transition", "field", "allowed"), [
    ([{"t": 5.0, "shape": {"kind": "v"}}, {"t": 4.0, "shape": {"kind": "line"}}], None,
     "events[1].t", "in time order"),
    ([{"t": 31.0, "shape": {"kind": "v"}}], None, "events[0].t", "<= 30"),
    ([{"t": 1.0, "slot": {"robot": "lead", "distance": 2.0, "bearing_deg": 0.0}}], None,
     "events[0].slot.robot", "one of f1, f2"),
    ([{"t": 1.0, "slot": {"robot": "f1", "distance": -2.0, "bearing_deg": 0.0}}], None,
     "events[0].slot.distance", "> 0"),
    ([{"t": 1.0, "shape": {"kind": "v"}, "slot": {"robot": "f1"}}], None,
     "events[0].(kind)", "exactly one of slot, shape, gains, controller, follows, leader_profile"),
    ([{"t": 1.0}], None, "events[0].(kind)", "exactly one of slot, shape, gains, controller"),
    ([{"t": 1.0, "follows": {"robot": "f1", "follows": "f1"}}], None,
     "events[0].follows.follows", "one of lead, f2"),
    ([{"t": 1.0, "follows": {"robot": "f1", "follows": "f2"}},
      {"t": 2.0, "follows": {"robot": "f2", "follows": "f1"}}], None,
     "events[1].follows.follows", "reaches the leader"),
    ([{"t": 1.0, "follows": {"robot": "f1", "follows": "f2"}},
      {"t": 2.0, "follows": {"robot": "f1", "follows": "lead"}},
      {"t": 3.0, "follows": {"robot": "f2", "follows": "f1"}}], None,
     "events[2].follows.follows", "does not follow this one at any time"),
    ([{"t": 1.0, "shape": {"kind": "blob"}}], None, "events[0].shape.kind", "one of line"),
    ([{"t": 1.0, "shape": {"kind": "v"}, "why": 1}], None, "events[0].why", "known keys"),
    ([], {"distance_rate": 0.0}, "transition.distance_rate", "> 0"),
    ([], {"speed": 1.0}, "transition.speed", "known keys"),
    ({"t": 1.0}, None, "events", "a list"),
])
def test_a_bad_event_or_limit_is_refused_naming_the_field(
        events: object, transition: object, field: str, allowed: str) -> None:
    error = _error(events, transition)
    assert error.field == field
    assert allowed in error.allowed


def test_an_event_takes_effect_at_the_first_step_at_or_after_its_time() -> None:
    assert [event_step(t, 0.01) for t in (0.0, 0.3, 0.304, 10.0, 0.30000000001)] == [
        0, 30, 31, 1000, 30]


def test_a_scenario_cut_short_keeps_only_the_events_before_its_end() -> None:
    scenario = load_scenario(resolve("reshape"))
    assert [event.t for event in scenario.events] == [10.0, 17.0, 22.0, 26.0, 30.0]
    assert [event.t for event in scenario.with_duration(25.0).events] == [10.0, 17.0, 22.0]
    cut = scenario.with_duration(5.0)
    assert cut.formation.plans == () == cut.formation.retunes


def test_a_gains_event_retunes_one_follower_from_its_step_keeping_the_other_gains() -> None:
    scenario = parse_scenario(_scenario([
        {"t": 3.0, "gains": {"robot": "f2", "k_x": 2.0}},
        {"t": 6.0, "gains": {"robot": "f2", "k_y": 5.0}}]), "s.yaml")
    assert [(e.kind, e.followers) for e in scenario.events] == [
        (EventKind.GAINS, ("f2",)), (EventKind.GAINS, ("f2",))]
    none, (first, second) = scenario.formation.retunes
    assert none == ()
    assert (first.step, first.controller.gains) == (300, FrontPointGains(k_x=2.0, k_y=4.0))
    assert (second.step, second.controller.gains) == (600, FrontPointGains(k_x=2.0, k_y=5.0))
    assert scenario.formation.plans == ()


def test_a_controller_event_switches_the_law_keeping_the_reference() -> None:
    scenario = parse_scenario(_scenario([
        {"t": 2.0, "controller": {"robot": "f1", "name": "backstepping",
                                  "gains": {"k1": 2.5}}},
        {"t": 4.0, "gains": {"robot": "f1", "k2": 7.0}}]), "s.yaml")
    (switch, retune), none = scenario.formation.retunes
    assert none == ()
    first = scenario.formation.followers[0].controller
    assert (switch.step, switch.controller.name) == (200, ControllerName.BACKSTEPPING)
    assert switch.controller.reference is first.reference
    assert switch.controller.gains == BacksteppingGains(k1=2.5)
    assert retune.controller.gains == BacksteppingGains(k1=2.5, k2=7.0)
    assert [e.kind for e in scenario.events] == [EventKind.CONTROLLER, EventKind.GAINS]


def test_a_controller_event_that_changes_the_reference_is_refused_naming_it() -> None:
    error = _error([{"t": 2.0, "controller": {"robot": "f1", "name": "cascade",
                                              "reference": "eq11"}}])
    assert error.field == "events[0].controller.reference"
    assert error.allowed == "one of feasible"


@pytest.mark.parametrize(("gains", "field", "allowed"), [
    ({"robot": "f2", "k_z": 1.0}, "events[0].gains.k_z", "known keys"),
    ({"robot": "f2", "k_x": 0.0}, "events[0].gains.k_x", "> 0"),
    ({"robot": "boss", "k_x": 1.0}, "events[0].gains.robot", "one of f1, f2"),
])
def test_a_bad_gains_event_is_refused_naming_the_field(
        gains: object, field: str, allowed: str) -> None:
    error = _error([{"t": 1.0, "gains": gains}])
    assert error.field == field and allowed in error.allowed


def test_a_leader_profile_event_ends_the_segment_driven_then_and_starts_its_own() -> None:
    document = yaml.safe_load(_scenario([
        {"t": 12.004, "leader_profile": {"kind": "circle", "speed": 1.5, "radius": 6.0}}]))
    document["leader_profile"] = [{"kind": "straight", "speed": 1.0, "duration": 5.0},
                                  {"kind": "constant", "nu": 0.5, "omega": 0.1}]
    scenario = parse_scenario(yaml.safe_dump(document), "s.yaml")
    first, second, third = scenario.formation.leader.profile.segments
    assert first.duration == 5.0 and second.duration == pytest.approx(7.01)
    assert isinstance(third, Circle) and (third.speed, third.radius) == (1.5, 6.0)
    assert math.isinf(third.duration)
    (event,) = scenario.events
    assert event.kind is EventKind.LEADER_PROFILE and event.followers == ("f1", "f2")


def test_a_leader_profile_event_with_a_duration_is_refused() -> None:
    error = _error([{"t": 1.0, "leader_profile": {"kind": "straight", "speed": 1.0,
                                                   "duration": 3.0}}])
    assert error.field == "events[0].leader_profile.duration"
