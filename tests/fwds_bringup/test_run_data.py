"""Reading a bag back: SimResult -> bag -> RunData reproduces the run; bad bags are named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores.ros2_jazzy import builtin_interfaces__msg__Time as Time
from rosbags.typesys.stores.ros2_jazzy import rosgraph_msgs__msg__Clock as Clock

from fwds_bringup.run_data import BagError, RunData, read_run
from fwds_bringup.sim_bag import SCENARIO_KEY, SCENARIO_NAME_KEY, write_sim_bag
from fwds_kinematics.angles import wrap
from fwds_kinematics.batch import (
    Formation,
    InitialState,
    SimResult,
    Timing,
    simulate,
)
from fwds_kinematics.contract import CLOCK_TOPIC, Mode
from fwds_kinematics.errors import FwdsError
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import Posture
from tests.support.bringup_support import mixed_formation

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
    with pytest.raises(BagError, match="nowhere: no such bag directory") as caught:
        read_run(missing)
    assert isinstance(caught.value, FwdsError)
    assert caught.value.path == missing


def test_a_directory_without_metadata_raises_a_bag_error(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    with pytest.raises(BagError, match=r"no metadata\.yaml"):
        read_run(tmp_path / "bag")


def test_a_truncated_mcap_file_raises_a_bag_error(bag: Path, tmp_path: Path) -> None:
    copy = tmp_path / "bag"
    copy.mkdir()
    for part in bag.iterdir():
        data = part.read_bytes()
        (copy / part.name).write_bytes(data[: len(data) // 2] if part.suffix == ".mcap" else data)
    with pytest.raises(BagError, match=str(copy)):
        read_run(copy)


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
