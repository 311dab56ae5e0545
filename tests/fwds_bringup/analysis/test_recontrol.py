"""``fwds recontrol``'s plan and comparison, without DDS: the new controller and its node's
parameters, every step of the bag, the summary, a comparison of the recorded controller with
itself (nothing apart, and comparison.json's schema), and each bad input refused with exit 2
before anything starts.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest
from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from fwds_bringup.analysis.recontrol import (
    compare,
    controller_params,
    override,
    plan,
    read_scenario,
    summary_table,
)
from fwds_bringup.bag.keys import SCENARIO_KEY
from fwds_bringup.bag.reader import read_bag
from fwds_bringup.cli import EXIT_BAD_INPUT, main
from fwds_bringup.launch.params import node_specs
from fwds_bringup.scenario.scenario import Scenario
from fwds_kinematics.controllers import (
    LAWS,
    CascadeGains,
    ControllerName,
    FrontPointGains,
)
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.reference import ReferenceKind
from fwds_sim.wire.contract import (
    LEADER_POSTURE_TOPIC,
    RunMode,
    joint_states_topic,
    odom_topic,
)
from tests.support import recontrol_support
from tests.support.bringup_support import run_sim
from tests.support.metrics_support import valid_comparison
from tests.support.recontrol_support import STEPS

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_JOINT_STATE = "sensor_msgs/msg/JointState"


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A ``fwds sim`` run's directory (bag/, metrics.json)."""
    return recontrol_support.sim_run(tmp_path_factory.mktemp("sim"))


def _scenario(run_dir: Path) -> Scenario:
    return read_scenario(read_bag(run_dir / "bag"))


# --- the plan (no DDS) -----------------------------------------------------------------------


def test_without_changes_the_new_controller_is_the_recorded_one(sim_run: Path) -> None:
    recorded = _scenario(sim_run).formation.followers[0].controller
    assert override(recorded, None, (), None) == recorded
    assert recorded.name is ControllerName.CASCADE


def test_another_law_comes_at_its_defaults_and_gains_and_reference_go_over_it() -> None:
    recorded = ControllerSpec(ControllerName.CASCADE, CascadeGains(k0=2.0),
                              ReferenceKind.FEASIBLE)
    law = LAWS[ControllerName.FRONT_POINT]
    assert override(recorded, ControllerName.FRONT_POINT, (), None) == ControllerSpec(
        ControllerName.FRONT_POINT, FrontPointGains(), law.default_reference)
    changed = override(recorded, None, (("lam", "3.5"),), ReferenceKind.EQ11)
    assert changed == ControllerSpec(ControllerName.CASCADE, CascadeGains(k0=2.0, lam=3.5),
                                     ReferenceKind.EQ11)


@pytest.mark.parametrize(("gain", "named", "allowed"), [
    (("k_q", "1"), "k_q", "a gain of cascade: k0, lam"),
    (("k0", "-1"), "k0", "a finite number > 0"),
    (("k0", "nan"), "k0", "a finite number > 0"),
    (("lam", "fast"), "lam", "a finite number > 0"),
])
def test_a_bad_gain_is_refused_naming_it_and_what_the_law_allows(
        gain: tuple[str, str], named: str, allowed: str) -> None:
    recorded = ControllerSpec(ControllerName.CASCADE, CascadeGains(), ReferenceKind.FEASIBLE)
    with pytest.raises(ConfigError) as caught:
        override(recorded, None, (gain,), None)
    assert (caught.value.source, caught.value.field, caught.value.allowed) == (
        "--gain", named, allowed)


def test_a_follower_on_an_impaired_link_is_refused_naming_it(tmp_path: Path) -> None:
    links = {"followers": {"follower2": {"posture": {"delay": 0.1}}}}
    bag = run_sim(tmp_path, "default", 1.0, links=links) / "bag"
    with pytest.raises(ConfigError) as caught:
        plan(bag, "follower2")
    assert (caught.value.field, caught.value.found) == ("--follower", "follower2")
    assert plan(bag, "follower1").follower == "follower1"


def test_the_scenario_text_carries_the_override_and_nothing_else_changes(sim_run: Path) -> None:
    scenario = _scenario(sim_run)
    spec = ControllerSpec(ControllerName.FRONT_POINT, FrontPointGains(k_y=7.25),
                          ReferenceKind.EQ11)
    changed = scenario.with_controller(spec, "follower1")
    assert changed.formation.followers[0].controller == spec
    assert changed.formation.followers[1] == scenario.formation.followers[1]
    assert dataclasses.replace(changed.formation.followers[0],
                               controller=scenario.formation.followers[0].controller) == (
        scenario.formation.followers[0])
    assert (changed.name, changed.timing, changed.initial, changed.formation.leader) == (
        scenario.name, scenario.timing, scenario.initial, scenario.formation.leader)
    assert "7.25" in changed.text


def test_the_controller_gets_the_parameters_fwds_run_gives_it_with_this_graphs_gate_and_source(
        sim_run: Path) -> None:
    scenario = _scenario(sim_run)
    node = controller_params(scenario, "follower2")
    (run_node,) = [s for s in node_specs(scenario, RunMode.LOCKSTEP)
                   if s.name == "controller_follower2"]
    gate = {"subscribers", "publishers", "sources"}
    assert {k: v for k, v in node.parameters.items() if k not in gate} == {
        k: v for k, v in run_node.parameters.items() if k not in gate}
    assert node.parameters["control_dt"] == pytest.approx(0.02)  # control_every 2
    assert node.parameters["subscribers"] == ["/follower2/cmd_drive=1",
                                              "/follower2/controller_state=1", "/diagnostics=1"]
    assert node.parameters["publishers"] == [
        "/formation/leader_posture=1", "/follower2/odom=1", "/follower2/joint_states=1"]
    # The posture comes from this process, not from a leader driver.
    assert node.parameters["sources"] == ["/formation/leader_posture=/fwds_recontrol"]


def test_the_plan_holds_every_step_of_the_bag(sim_run: Path) -> None:
    planned = plan(sim_run / "bag", "follower1")
    assert [s.k for s in planned.steps] == list(range(STEPS))
    assert [s.stamp_ns for s in planned.steps] == [k * 10_000_000 for k in range(STEPS)]
    assert len(planned.recorded_commands) == len(planned.recorded_statuses) == STEPS


def test_the_recorded_controller_compared_with_itself_is_nothing_apart_and_fits_the_schema(
        sim_run: Path, tmp_path: Path) -> None:
    planned = plan(sim_run / "bag", "follower1")
    comparison = compare(planned, planned.recorded_commands, planned.recorded_statuses)
    path = tmp_path / "comparison.json"
    path.write_text(json.dumps(comparison, allow_nan=False))
    checked = valid_comparison(path)
    assert checked["steps"] == checked["steps_in_scenario"] == STEPS
    assert {e["max_abs_difference"] for e in checked["commands"].values()} == {0.0}
    assert checked["recorded"] == checked["new"]


def test_the_summary_shows_a_dash_for_what_was_not_finite(sim_run: Path) -> None:
    planned = plan(sim_run / "bag", "follower1")
    comparison = compare(planned, planned.recorded_commands, planned.recorded_statuses)
    comparison["recorded"]["saturation_time_s"] = 1.5
    comparison["recorded"]["frame_switches"] = 3
    comparison["commands"] = {"front_wheel": {
        "max_abs_difference": None, "rms_difference": None, "max_abs_recorded": 2.0,
        "max_abs_new": None}}
    table = summary_table(comparison)
    (row,) = [line for line in table.splitlines() if line.startswith("front_wheel")]
    assert row.split() == ["front_wheel", "-", "-", "2.000", "-"]
    assert "1.500" in table and " 3" in table


# --- bad input: exit 2, nothing started (no DDS) -------------------------------------------


def _write_bag(path: Path, messages: list[tuple[str, str, int, bytes]],
               custom: dict[str, str]) -> None:
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    for key, value in custom.items():
        writer.set_custom_data(key, value)
    writer.open()
    connections: dict[str, Any] = {}
    for topic, msgtype, log_ns, raw in messages:
        if topic not in connections:
            connections[topic] = writer.add_connection(topic, msgtype, typestore=_TYPESTORE)
        writer.write(connections[topic], log_ns, raw)
    writer.close()


def _stamped(msgtype: str, stamp_ns: int) -> bytes:
    """A message of ``msgtype`` (Odometry or JointState) stamped ``stamp_ns``, serialized."""
    header = Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
                    frame_id="world")
    if msgtype == "nav_msgs/msg/Odometry":
        return bytes(serialize_message(Odometry(header=header)))
    return bytes(serialize_message(JointState(header=header, name=["front_steer"],
                                              position=[0.0], velocity=[0.0])))


def _bad(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == EXIT_BAD_INPUT
    return capsys.readouterr().err


def test_a_bag_without_the_scenario_exits_2_naming_the_bag_and_what_is_missing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "foreign"
    _write_bag(bag, [(LEADER_POSTURE_TOPIC, "sensor_msgs/msg/JointState", 0,
                      _stamped("sensor_msgs/msg/JointState", 0))], {})
    err = _bad(["recontrol", str(bag), "--follower", "follower1", "--out",
                str(tmp_path / "out")], capsys)
    assert str(bag) in err and SCENARIO_KEY in err
    assert not (tmp_path / "out").exists()


def test_a_realtime_bag_exits_2_saying_recontrol_needs_lockstep_stamps(
        sim_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = read_bag(sim_run / "bag").custom_data[SCENARIO_KEY]
    wall = 1_790_000_000_123_000_000  # realtime stamps are wall-clock times
    bag = tmp_path / "realtime"
    _write_bag(bag, [(topic, msgtype, wall + k * 10**7, _stamped(msgtype, wall + k * 10**7))
                     for k in range(3)
                     for topic, msgtype in ((LEADER_POSTURE_TOPIC, "sensor_msgs/msg/JointState"),
                                            (odom_topic("follower1"), "nav_msgs/msg/Odometry"),
                                            (joint_states_topic("follower1"),
                                             "sensor_msgs/msg/JointState"))],
               {SCENARIO_KEY: text})
    err = _bad(["recontrol", str(bag), "--follower", "follower1", "--out",
                str(tmp_path / "out")], capsys)
    assert str(bag) in err and "lockstep" in err and str(wall) in err


def test_an_unknown_follower_exits_2_listing_the_bags_followers(
        sim_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    err = _bad(["recontrol", str(sim_run / "bag"), "--follower", "leader", "--out",
                str(tmp_path / "out")], capsys)
    assert "--follower" in err and "follower1, follower2" in err and "'leader'" in err


@pytest.mark.parametrize(("argv", "expected"), [
    (["--gain", "k_y=2"], "--gain: k_y: expected a gain of cascade: k0, lam"),
    (["--controller", "front_point", "--gain", "k0=2"],
     "--gain: k0: expected a gain of front_point: k_x, k_y, k_psi"),
    (["--gain", "lam=0"], "--gain: lam: expected a finite number > 0, found '0'"),
    (["--gain", "lam"], "expected NAME=VALUE, found 'lam'"),
])
def test_a_bad_gain_exits_2_naming_it_and_what_the_law_allows(
        argv: list[str], expected: str, sim_run: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    command = ["recontrol", str(sim_run / "bag"), "--follower", "follower1", "--out",
               str(tmp_path / "out"), *argv]
    if "=" not in argv[-1]:  # argparse's own refusal
        with pytest.raises(SystemExit) as exited:
            main(command)
        assert exited.value.code == EXIT_BAD_INPUT
        err = capsys.readouterr().err
    else:
        err = _bad(command, capsys)
    assert expected in err
    assert not (tmp_path / "out").exists()


def test_a_missing_bag_exits_2_naming_it(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    err = _bad(["recontrol", str(tmp_path / "nothing"), "--follower", "f", "--out",
                str(tmp_path / "out")], capsys)
    assert "nothing" in err


