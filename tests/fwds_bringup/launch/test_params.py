"""The nodes of a run and their parameters follow docs/dds_stack.md (pure, no DDS)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from fwds_bringup.launch.graph import (
    CAR_MODULE,
    CONTROLLER_MODULE,
    LEADER_MODULE,
    LEADER_NODE,
    LINK_MODULE,
    RECORDER,
    NodeSpec,
    graph,
    publisher_counts,
    subscription_counts,
    topics,
)
from fwds_bringup.launch.params import node_specs, params_document, write_params
from fwds_bringup.scenario.scenario import Scenario, load_scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.compiled.engine import Engine
from fwds_sim.wire.contract import RunMode
from fwds_sim.wire.qos import DEFAULT_REALTIME

ROBOT_KEYS = {"model", "wheelbase", "wheel_radius", "limits.max_speed",
              "limits.max_steer_rate", "limits.max_steer", "limits.jam_angle"}
COMMON_KEYS = {"robot", "mode", "dt", "rate_hz", "subscribers", "publishers",
               "realtime_inputs", "realtime_depth", "sources"}


def _default() -> Scenario:
    return load_scenario(resolve("default"))


def _by_name(specs: tuple[NodeSpec, ...]) -> dict[str, NodeSpec]:
    return {spec.name: spec for spec in specs}


def _counts(spec: NodeSpec, name: str = "subscribers") -> dict[str, int]:
    entries = spec.parameters[name]
    assert isinstance(entries, list)
    return {topic: int(count) for topic, _, count in (str(e).rpartition("=") for e in entries)}


def test_one_car_per_robot_one_driver_one_controller_per_follower() -> None:
    specs = node_specs(_default(), RunMode.LOCKSTEP)
    assert [(s.name, s.module) for s in specs] == [
        ("car_leader", CAR_MODULE), ("car_follower1", CAR_MODULE),
        ("car_follower2", CAR_MODULE), (LEADER_NODE, LEADER_MODULE),
        ("controller_follower1", CONTROLLER_MODULE), ("controller_follower2", CONTROLLER_MODULE)]


def test_every_node_has_exactly_the_documented_parameters() -> None:
    nodes = _by_name(node_specs(_default(), RunMode.LOCKSTEP))
    car = COMMON_KEYS | ROBOT_KEYS | {"initial.x", "initial.y", "initial.theta", "initial.phi",
                                      "steps", "command_timeout", "link", "engine"}
    driver = COMMON_KEYS | ROBOT_KEYS | {f"profile.{k}" for k in (
        "kind", "duration", "nu", "omega", "speed", "radius", "turn", "period")} | {
        "robots", "wheelbases", "marker_period", "stale_timeout", "engine"}
    controller = COMMON_KEYS | ROBOT_KEYS | {
        "leader", "follows", "followable", "followable_wheelbases", "broadcast",
        "slot.distance", "slot.bearing", "controller",
        "reference", "gains.k_x", "gains.k_y", "gains.k_psi", "control_dt",
        "divergence_distance", "stale_timeout", "max_decel", "link", "prediction_horizon",
        "leader_conflict", "engine", "transition.distance_rate", "transition.bearing_rate"}
    assert set(nodes["car_leader"].parameters) == car
    assert set(nodes[LEADER_NODE].parameters) == driver
    assert set(nodes["controller_follower2"].parameters) == controller


def test_values_come_from_the_scenario_in_si_units() -> None:
    scenario = _default()
    nodes = _by_name(node_specs(scenario, RunMode.LOCKSTEP))
    car = nodes["car_follower1"].parameters
    assert car["robot"] == "follower1"
    assert car["initial.theta"] == pytest.approx(math.radians(-15.0))
    assert car["initial.phi"] == pytest.approx(math.radians(45.0))
    assert car["limits.max_steer"] == pytest.approx(math.radians(89.0))
    assert car["steps"] == 4000
    assert car["dt"] == 0.01
    assert car["rate_hz"] == 100.0
    controller = nodes["controller_follower1"].parameters
    assert controller["slot.bearing"] == pytest.approx(math.radians(-45.0))
    assert controller["controller"] == "front_point"
    assert controller["reference"] == "feasible"
    assert controller["gains.k_y"] == 4.0
    assert controller["rate_hz"] == 50.0
    assert controller["control_dt"] == 0.01
    driver = nodes[LEADER_NODE].parameters
    assert driver["profile.kind"] == ["circle"]
    assert driver["profile.duration"] == [math.inf]
    assert driver["profile.turn"] == ["left"]
    assert driver["robots"] == ["leader", "follower1", "follower2"]


def test_the_cars_driver_and_controllers_step_on_the_engine_asked_for_numba_by_default(
        ) -> None:
    for engine, asked in ((Engine.NUMBA, ()), (Engine.NUMPY, (Engine.NUMPY,))):
        nodes = node_specs(_default(), RunMode.LOCKSTEP, DEFAULT_REALTIME, *asked)
        assert {n.name: n.parameters.get("engine") for n in nodes} == {
            n.name: engine.value if n.module in (CAR_MODULE, CONTROLLER_MODULE, LEADER_MODULE)
            else None for n in nodes}


def test_each_guarded_input_trusts_only_the_nodes_the_graph_has_publish_it() -> None:
    nodes = _by_name(node_specs(_default(), RunMode.LOCKSTEP))
    assert nodes["controller_follower1"].parameters["sources"] == [
        "/formation/leader_posture=/leader_driver"]
    assert nodes["car_follower2"].parameters["sources"] == [
        "/follower2/cmd_drive=/controller_follower2"]
    assert nodes["car_leader"].parameters["sources"] == ["/leader/cmd_drive=/leader_driver"]
    assert nodes[LEADER_NODE].parameters["sources"] == ["/clock=/fwds_recorder"]
    # Realtime has no clock; odometry and statuses are not guarded.
    realtime = _by_name(node_specs(_default(), RunMode.REALTIME))
    assert realtime[LEADER_NODE].parameters["sources"] == []
    assert nodes["controller_follower1"].parameters["leader_conflict"] == "hold"


def test_realtime_controllers_step_by_their_period() -> None:
    nodes = _by_name(node_specs(_default(), RunMode.REALTIME))
    assert nodes["controller_follower1"].parameters["control_dt"] == pytest.approx(1 / 50)
    assert nodes["controller_follower1"].parameters["mode"] == "realtime"


def test_subscriber_counts_include_every_subscription_and_the_recorder() -> None:
    nodes = _by_name(node_specs(_default(), RunMode.LOCKSTEP))
    # Leader odometry: the driver and the recorder; a follower's: its controller and the
    # recorder. A controller state: the driver (the follower's state and target, for the
    # markers) and the recorder. /diagnostics: the recorder only.
    assert _counts(nodes["car_leader"]) == {
        "/leader/odom": 2, "/leader/joint_states": 2, "/diagnostics": 1}
    assert _counts(nodes["car_follower2"]) == {
        "/follower2/odom": 2, "/follower2/joint_states": 2, "/diagnostics": 1}
    assert _counts(nodes[LEADER_NODE]) == {
        "/leader/cmd_drive": 2, "/formation/leader_posture": 3, "/formation/markers": 1,
        "/diagnostics": 1}
    assert _counts(nodes["controller_follower1"]) == {
        "/follower1/cmd_drive": 2, "/follower1/controller_state": 2, "/diagnostics": 1}


def test_publisher_counts_cover_every_subscription() -> None:
    nodes = _by_name(node_specs(_default(), RunMode.LOCKSTEP))
    assert _counts(nodes["car_follower1"], "publishers") == {"/follower1/cmd_drive": 1}
    driver = _counts(nodes[LEADER_NODE], "publishers")
    # Each controller its state; the recorder the clock the driver waits for in lockstep.
    assert driver["/follower1/controller_state"] == driver["/follower2/controller_state"] == 1
    assert driver["/clock"] == 1
    assert driver["/leader/odom"] == 1
    assert "/diagnostics" not in driver
    assert "/follower2/odom" not in driver  # the markers take the followers' states
    assert _counts(nodes["controller_follower2"], "publishers") == {
        "/formation/leader_posture": 1, "/follower2/odom": 1, "/follower2/joint_states": 1}
    realtime = _by_name(node_specs(_default(), RunMode.REALTIME))[LEADER_NODE]
    assert "/clock" not in _counts(realtime, "publishers")


def test_the_recorder_subscribes_to_every_topic_of_the_run() -> None:
    scenario = _default()
    endpoints = graph(scenario, RunMode.LOCKSTEP)
    recorder = endpoints[-1]
    assert recorder.node == RECORDER
    published = {t for e in endpoints for t in e.publishes}
    assert published <= set(recorder.subscribes)
    assert {t.name for t in topics(scenario)} - set(recorder.subscribes) == {
        "/fwds/ready", "/fwds/start"}  # transient local: they need no matching
    assert publisher_counts(scenario, RunMode.LOCKSTEP)["/clock"] == 1
    assert subscription_counts(scenario, RunMode.LOCKSTEP)["/clock"] == 2


def test_a_multi_segment_profile_becomes_parallel_arrays() -> None:
    text = resolve("default").read_text().replace(
        "  - {kind: circle, speed: 1.0, radius: 5.0, turn: left}",
        "  - {kind: constant, nu: 0.5, omega: 0.1, duration: 2.0}\n"
        "  - {kind: straight, speed: 1.0, duration: 3.0}\n"
        "  - {kind: figure_eight, speed: 1.0, period: 40.0}")
    driver = _by_name(node_specs(parse_scenario(text, "test"), RunMode.LOCKSTEP))[LEADER_NODE]
    p = driver.parameters
    assert p["profile.kind"] == ["constant", "straight", "figure_eight"]
    assert p["profile.duration"] == [2.0, 3.0, math.inf]
    assert p["profile.nu"] == [0.5, 0.0, 0.0]
    assert p["profile.speed"] == [0.0, 1.0, 1.0]
    assert p["profile.period"] == [0.0, 0.0, 40.0]
    assert p["profile.turn"] == ["", "", ""]


def test_params_file_nests_dotted_names_and_round_trips_exactly(tmp_path: Path) -> None:
    spec = _by_name(node_specs(_default(), RunMode.LOCKSTEP))["car_follower1"]
    path = write_params(spec, tmp_path / "params")
    assert path == tmp_path / "params" / "car_follower1.yaml"
    document = yaml.safe_load(path.read_text())
    assert list(document) == ["car_follower1"]
    params = document["car_follower1"]["ros__parameters"]
    assert params["initial"]["theta"] == spec.parameters["initial.theta"]  # bit for bit
    assert params["limits"]["max_steer"] == spec.parameters["limits.max_steer"]
    assert ".inf" in params_document(_by_name(node_specs(_default(), RunMode.LOCKSTEP))[
        LEADER_NODE])


def test_double_arrays_hold_only_floats() -> None:
    # A ROS params file refuses an array that mixes 0 and 0.5.
    for spec in node_specs(_default(), RunMode.LOCKSTEP):
        for name, value in spec.parameters.items():
            if isinstance(value, list) and value and not isinstance(value[0], str):
                assert all(type(v) is float for v in value), name


LINKED = """
links:
  posture: {delay: 0.1, jitter: {kind: uniform, scale: 0.02, bound: 0.02}, seed: 7,
            bursts: {p: 0.1, r: 0.5}, outages: [[1.0, 2.0], [3.0, 3.5]],
            corrupt: {probability: 0.1, kind: nan}}
  followers: {follower2: {posture: {}}}
  prediction: {kind: model, horizon: 0.25}
"""


def _linked() -> Scenario:
    return parse_scenario(resolve("default").read_text() + LINKED, "linked")


def test_an_impaired_link_puts_a_link_node_between_the_leader_and_its_follower() -> None:
    for mode in RunMode:
        nodes = _by_name(node_specs(_linked(), mode))
        assert nodes["link_follower1"].module == LINK_MODULE
        assert "link_follower2" not in nodes  # its own link is perfect
        link = nodes["link_follower1"]
        assert _counts(link, "publishers") == {"/formation/leader_posture": 1}
        # Its copies: the controller and the recorder; its status: in lockstep the controller
        # too (it says when a step's copies are all in).
        status = 2 if mode is RunMode.LOCKSTEP else 1
        assert _counts(link) == {"/follower1/leader_posture": 2,
                                 "/follower1/link_status": status}
        controller = _counts(nodes["controller_follower1"], "publishers")
        assert "/formation/leader_posture" not in controller
        assert controller["/follower1/leader_posture"] == 1
        assert ("/follower1/link_status" in controller) is (mode is RunMode.LOCKSTEP)
        assert nodes["controller_follower1"].parameters["link"] is True
        assert nodes["controller_follower2"].parameters["link"] is False
        assert nodes["controller_follower2"].parameters["prediction_horizon"] == 0.25
        # The leader's posture: two controllers' subscriptions became one and a link's.
        assert _counts(nodes[LEADER_NODE])["/formation/leader_posture"] == 3


def test_a_link_node_gets_the_link_spec_and_the_followers_stream() -> None:
    link = _by_name(node_specs(_linked(), RunMode.LOCKSTEP))["link_follower1"].parameters
    assert link["stream"] == 0
    assert (link["link.delay"], link["link.seed"], link["link.corruption"]) == (0.1, 7, "nan")
    assert (link["link.jitter.kind"], link["link.jitter.bound"]) == ("uniform", 0.02)
    assert link["link.bursts"] == [0.1, 0.5, 0.0, 1.0]
    assert link["link.outages"] == [1.0, 2.0, 3.0, 3.5]


def test_the_recorder_keeps_both_sides_of_every_link() -> None:
    names = {t.name for t in topics(_linked())}
    assert {"/formation/leader_posture", "/follower1/leader_posture",
            "/follower1/link_status"} <= names
    assert "/follower2/leader_posture" not in names


def test_string_values_are_quoted_so_that_rcl_reads_them_as_strings() -> None:
    link = _by_name(node_specs(_linked(), RunMode.LOCKSTEP))["link_follower1"]
    document = params_document(link)
    assert "corruption: 'nan'" in document
    assert "robot: 'follower1'" in document
