"""Reading a bag back: SimResult -> bag -> RunData reproduces the run, from a rosbag2
directory or its bare MCAP file; a bag cut short reads back up to where it ends; bad bags and
missing topics are named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_jazzy import rosgraph_msgs__msg__Clock as Clock

from fwds_bringup.analysis.run_data import BatchTap, read_run
from fwds_bringup.analysis.series import RunData
from fwds_bringup.bag.batch_writer import write_sim_bag
from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.keys import SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve, shipped_names
from fwds_kinematics.angles import wrap
from fwds_kinematics.batch import (
    Formation,
    InitialState,
    SimResult,
    Timing,
    simulate,
)
from fwds_kinematics.compiled import engine
from fwds_kinematics.errors import FwdsError
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import Posture
from fwds_sim.wire.contract import CLOCK_TOPIC, Mode
from tests.support.bag_support import chunks, copy_without, cut_bag, mcap_file
from tests.support.bringup_support import assert_same_tree, mixed_formation, short_scenario

SCENARIO_YAML = "name: round-trip\n"
ATOL = 1e-12


@pytest.fixture(scope="module")
def formation() -> Formation:
    return mixed_formation()


@pytest.fixture(scope="module")
def result(formation: Formation) -> SimResult:
    initial = InitialState(Posture.of(0.0, 0.0, 3.0, np.arcsin(0.05)), (
        Posture.of(-1.5, 0.5, np.deg2rad(-15.0), np.deg2rad(45.0)),
        Posture.of(-0.5, -0.5, np.deg2rad(-15.0), np.deg2rad(-45.0))))
    return simulate(formation, initial, Timing(0.01, 3.0))


@pytest.fixture(scope="module")
def bag(result: SimResult, formation: Formation, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("run_data") / "bag"
    write_sim_bag(result, formation, "round-trip", SCENARIO_YAML, path)
    return path


@pytest.fixture(scope="module")
def run(bag: Path) -> RunData:
    return read_run(bag)


def test_the_scenario_and_the_leader_come_back(run: RunData, bag: Path) -> None:
    assert (run.bag, run.scenario_name, run.scenario_yaml) == (bag, "round-trip", SCENARIO_YAML)
    assert run.leader == "leader"
    assert list(run.robots) == ["leader", "f1", "f2"]
    assert list(run.followers) == ["f1", "f2"]


def test_robot_series_equal_the_simulated_motion(
        run: RunData, result: SimResult, formation: Formation) -> None:
    robots = [(result.leader, formation.leader.robot)] + [
        (f.car, spec.robot) for f, spec in zip(result.followers, formation.followers,
                                               strict=True)]
    for trace, robot in robots:
        series, p = run.robots[trace.name], trace.posture
        np.testing.assert_allclose(series.time, result.time, rtol=0, atol=ATOL)
        np.testing.assert_allclose(series.x, p.x, rtol=0, atol=ATOL)
        np.testing.assert_allclose(series.y, p.y, rtol=0, atol=ATOL)
        np.testing.assert_allclose(wrap(series.theta - p.theta), 0.0, rtol=0, atol=ATOL)
        np.testing.assert_allclose(series.phi, p.phi, rtol=0, atol=ATOL)
        speed = MODELS[robot.model].front_speed(trace.command.nu, p.phi)
        np.testing.assert_allclose(series.speed, np.where(trace.jammed, 0.0, speed), rtol=0,
                                   atol=ATOL)
        np.testing.assert_allclose(series.cmd_time, result.time, rtol=0, atol=ATOL)
        np.testing.assert_allclose(series.cmd_wheel_rate, trace.command.nu / robot.wheel_radius,
                                   rtol=0, atol=ATOL)
        np.testing.assert_allclose(series.cmd_omega, trace.command.omega, rtol=0, atol=ATOL)


def test_heading_is_unwrapped_across_plus_minus_pi(run: RunData, result: SimResult) -> None:
    # The leader starts at 3 rad and turns left, through pi.
    theta = run.robots["leader"].theta
    assert theta[-1] > np.pi
    np.testing.assert_allclose(theta, result.leader.posture.theta, rtol=0, atol=ATOL)


def test_controller_series_equal_the_simulated_controller_view(
        run: RunData, result: SimResult) -> None:
    for follower in result.followers:
        series, ref = run.followers[follower.car.name], follower.reference
        np.testing.assert_allclose(series.time, result.time, rtol=0, atol=ATOL)
        for read, simulated in ((series.position_error, follower.position_error),
                                (series.heading_error, follower.heading_error),
                                (series.reference_x, ref.x), (series.reference_y, ref.y),
                                (series.reference_theta, ref.theta),
                                (series.reference_phi, ref.phi)):
            assert np.array_equal(read, simulated)
        assert np.array_equal(series.frame_switches, follower.frame_switches)
        assert np.array_equal(series.saturated, follower.car.saturated)
        for read_flag, simulated_flag in ((series.guarded, follower.guarded),
                                          (series.blown_up, follower.blown_up),
                                          (series.infeasible, follower.infeasible),
                                          (series.diverged, follower.diverged)):
            assert np.array_equal(read_flag, simulated_flag)
        assert set(series.mode) == {Mode.TRACKING}
        assert not series.rejected.any()


def test_car_status_comes_back_at_the_status_period(run: RunData, result: SimResult) -> None:
    # The conventional follower must turn round to face the leader, and jams doing so.
    car, jammed = run.robots["f2"].car, result.followers[1].car.jammed
    rising = jammed & ~np.concatenate(([False], jammed[:-1]))
    assert rising.any()
    np.testing.assert_allclose(car.time, result.time[::10], rtol=0, atol=ATOL)
    assert np.array_equal(car.jammed, jammed[::10])
    assert np.array_equal(car.jam_events, np.cumsum(rising)[::10])


def test_a_missing_bag_raises_a_bag_error_naming_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere"
    with pytest.raises(BagError, match="nowhere: no such bag") as caught:
        read_run(missing)
    assert isinstance(caught.value, FwdsError)
    assert caught.value.path == missing


def test_a_directory_without_metadata_raises_a_bag_error(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match=r"no metadata\.yaml"):
        read_run(tmp_path / "bag")


def test_a_bag_cut_inside_its_first_chunk_raises_a_bag_error_saying_it_is_truncated(
        bag: Path, tmp_path: Path) -> None:
    first = chunks(mcap_file(bag))[0]
    copy = cut_bag(bag, tmp_path / "bag", (first.start + first.end) // 2, keep_metadata=True)
    with pytest.raises(BagError, match=r"bag\.mcap is truncated") as caught:
        read_run(copy)
    assert caught.value.path == copy


def _assert_prefix(cut: RunData, run: RunData) -> int:
    """Every series of ``cut`` is the start of ``run``'s; returns the odometry samples kept."""
    kept = run.robots[run.leader].time.size
    for name, robot in cut.robots.items():
        whole = run.robots[name]
        kept = min(kept, robot.time.size)
        for field in ("time", "x", "y", "theta", "phi", "speed", "yaw_rate", "cmd_time",
                      "cmd_wheel_rate", "cmd_omega"):
            part = getattr(robot, field)
            np.testing.assert_array_equal(part, getattr(whole, field)[: part.size], field)
        np.testing.assert_array_equal(robot.car.jam_events,
                                      whole.car.jam_events[: robot.car.time.size])
    for name, series in cut.followers.items():
        whole_series = run.followers[name]
        np.testing.assert_array_equal(series.time, whole_series.time[: series.time.size])
        np.testing.assert_array_equal(series.position_error,
                                      whole_series.position_error[: series.time.size])
    return kept


def test_a_bag_cut_short_reads_back_the_whole_runs_series_up_to_one_common_end(
        bag: Path, run: RunData, tmp_path: Path) -> None:
    first, second = chunks(mcap_file(bag))[:2]
    cut = read_run(cut_bag(bag, tmp_path / "bag", (second.start + second.end) // 2))
    assert cut.truncation is not None
    assert cut.truncation.size_bytes == (second.start + second.end) // 2
    assert (cut.scenario_name, cut.scenario_yaml) == ("", "")  # lost with metadata.yaml
    assert list(cut.robots) == list(run.robots)
    kept = _assert_prefix(cut, run)
    # The first chunk's last sample, or the one before where that sample's messages straddle
    # the chunks; every sampled series ends there.
    assert first.last_ns / 1e9 - 0.01 - 1e-9 <= cut.end_time <= first.last_ns / 1e9
    ends = {float(r.time[-1]) for r in cut.robots.values()} | {
        float(r.cmd_time[-1]) for r in cut.robots.values()} | {
        float(c.time[-1]) for c in cut.followers.values()}
    assert ends == {cut.end_time}
    assert kept < run.robots[run.leader].time.size


def test_a_bare_mcap_file_reads_back_as_its_bag_directory(bag: Path, run: RunData) -> None:
    bare = read_run(mcap_file(bag))
    # The scenario comes from the rosbag2 metadata the writer put at the file's end.
    assert (bare.scenario_name, bare.scenario_yaml) == (run.scenario_name, run.scenario_yaml)
    assert bare.truncation is None
    assert _assert_prefix(bare, run) == run.robots[run.leader].time.size


def test_a_bag_lacking_topics_a_report_needs_names_them(bag: Path, tmp_path: Path) -> None:
    copy = copy_without(bag, tmp_path / "bag", {"/f2/joint_states", "/f1/cmd_drive"})
    with pytest.raises(BagError, match=r"lacks topics a report needs: /f1/cmd_drive, "
                                        r"/f2/joint_states$") as caught:
        read_run(copy)
    assert caught.value.path == copy


def test_a_bag_without_controller_states_names_the_topic_and_without_one_the_robots(
        bag: Path, run: RunData, tmp_path: Path) -> None:
    states = {f"/{f}/controller_state" for f in run.followers}
    with pytest.raises(BagError, match="no controller state topic "
                                       r"\(/<robot>/controller_state"):
        read_run(copy_without(bag, tmp_path / "none", states))
    one = sorted(states)[0]
    with pytest.raises(BagError, match="expected one robot without a controller state"):
        read_run(copy_without(bag, tmp_path / "one", {one}))


def test_the_states_a_car_published_that_the_bag_lacks_are_counted(
        bag: Path, run: RunData, tmp_path: Path) -> None:
    assert run.recorder_dropouts == 0  # every state each car status counts is in the bag
    # Three odometries and a joint state gone, before the last car status of f1.
    dropped = {("/f1/odom", 3), ("/f1/odom", 40), ("/f1/odom", 100), ("/f2/joint_states", 7)}
    assert read_run(copy_without(bag, tmp_path / "bag", (), dropped)).recorder_dropouts == 4


def _clock_only_bag(path: Path, custom: dict[str, str]) -> None:
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for key, value in custom.items():
            writer.set_custom_data(key, value)
        connection = writer.add_connection(CLOCK_TOPIC, Clock.__msgtype__, typestore=typestore)
        writer.write(connection, 0, typestore.serialize_cdr(
            Clock(clock=Time(sec=0, nanosec=0)), Clock.__msgtype__))


def test_a_bag_without_the_scenario_raises_a_bag_error_naming_the_key(tmp_path: Path) -> None:
    _clock_only_bag(tmp_path / "bag", {SCENARIO_NAME_KEY: "x"})
    with pytest.raises(BagError, match=SCENARIO_KEY):
        read_run(tmp_path / "bag")


def test_a_bag_without_robots_raises_a_bag_error(tmp_path: Path) -> None:
    _clock_only_bag(tmp_path / "bag", {SCENARIO_NAME_KEY: "x", SCENARIO_KEY: ""})
    with pytest.raises(BagError, match="no robot odometry"):
        read_run(tmp_path / "bag")


@pytest.mark.parametrize("name", [
    pytest.param(name, marks=[] if name == "default" else [pytest.mark.slow])
    for name in shipped_names()])
def test_a_batch_run_collected_while_its_bag_is_written_equals_the_bag_read_back(
        name: str, tmp_path: Path) -> None:
    # The default scenario cut short for the fast tests; the others whole (slow).
    path = short_scenario(tmp_path, name, 3.0) if name == "default" else resolve(name)
    scenario = load_scenario(path)
    # Compiled: equal to numpy bit for bit on every shipped scenario (tests/fwds_kinematics/
    # compiled), and 20 times faster on the longest.
    result = engine.run(engine.Engine.NUMBA, scenario.formation, scenario.initial,
                        scenario.timing)
    tap = BatchTap(tmp_path / "bag")
    write_sim_bag(result, scenario.formation, scenario.name, scenario.text, tmp_path / "bag",
                  tap=tap)
    assert_same_tree(tap.run(scenario.name, scenario.text), read_run(tmp_path / "bag"))
