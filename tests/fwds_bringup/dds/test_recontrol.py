"""``fwds recontrol`` over DDS (a domain of each run's own, on loopback): the recorded
controller reproduces the recorded commands from a lockstep ``fwds run`` bag and from a
``fwds sim`` bag, and comparison.json matches docs/comparison.schema.json; another law or
other gains run to the end and differ by what comparison.json says; a controller that does
not answer, dies or is interrupted ends the run with its exit code, the bag closed. The 2 s
scenario mixes an FWDS follower on the cascade law and a conventional one on front_point,
with the law every second step (held in between).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.analysis.recontrol import plan, read_scenario
from fwds_bringup.bag.reader import Bag, read_bag
from fwds_bringup.cli import EXIT_FAILED, EXIT_OK, main
from fwds_bringup.dds.orchestrator import Status
from fwds_bringup.dds.recontrol import recontrol
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import Scenario, load_scenario
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    RunMode,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.time import first_stamp_ns
from tests.support import recontrol_support
from tests.support.bringup_support import run_sim
from tests.support.dds_support import (
    domain,
    interrupt,
    kill_node,
    processes_naming,
)
from tests.support.metrics_support import valid_comparison, valid_document
from tests.support.recontrol_support import DRIVE_JOINT, REPRODUCED, STEPS

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_JOINT_STATE = "sensor_msgs/msg/JointState"


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A ``fwds sim`` run's directory (bag/, metrics.json)."""
    return recontrol_support.sim_run(tmp_path_factory.mktemp("sim"))


@pytest.fixture(scope="module")
def live_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A lockstep ``fwds run``'s directory (bag/, metrics.json)."""
    from fwds_bringup.dds.orchestrator import run

    folder = tmp_path_factory.mktemp("live")
    scenario = load_scenario(recontrol_support.recontrol_scenario(folder, 2.0))
    assert run(scenario, RunOptions(folder / "run", RunMode.LOCKSTEP, domain())).status is (
        Status.OK)
    return folder / "run"


@pytest.fixture(scope="module")
def long_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 20 s ``fwds sim`` bag: 2,001 steps, a few seconds to drive."""
    return run_sim(tmp_path_factory.mktemp("long"), "default", 20.0) / "bag"


def _scenario(run_dir: Path) -> Scenario:
    return read_scenario(read_bag(run_dir / "bag"))


def _velocities(bag: Bag, topic: str) -> dict[str, list[float]]:
    columns: dict[str, list[float]] = {}
    for message in bag.messages:
        if message.topic == topic:
            joints = cast(Any, _TYPESTORE.deserialize_cdr(message.raw, _JOINT_STATE))
            for name, value in zip(joints.name, joints.velocity, strict=True):
                columns.setdefault(str(name), []).append(float(value))
    return columns


def _raws(bag: Bag, topic: str) -> list[bytes]:
    return [m.raw for m in bag.messages if m.topic == topic]


@pytest.mark.dds  # live_run is a fwds run
@pytest.mark.parametrize("follower", ["follower1", "follower2"])
def test_sim_and_live_bags_differ_in_the_state_velocities_not_in_what_the_controller_reads(
        follower: str, sim_run: Path, live_run: Path) -> None:
    # docs/dds_stack.md: a live car's sample k carries the command it held up to t_k, the batch
    # bag's the command answering t_k. The controller reads only the car's position, heading
    # and steering angle and the leader's posture, so both bags reproduce its commands
    # (test_the_recorded_controller_reproduces_the_recorded_commands).
    sim, live = read_bag(sim_run / "bag"), read_bag(live_run / "bag")
    topic = joint_states_topic(follower)
    sim_joints, live_joints = _velocities(sim, topic), _velocities(live, topic)
    steer_sim, steer_live = (np.asarray(v["front_steer"]) for v in (sim_joints, live_joints))
    assert np.max(np.abs(steer_live - steer_sim)) > 0.1
    np.testing.assert_allclose(steer_live[1:], steer_sim[:-1], rtol=0, atol=1e-12)
    assert steer_live[0] == 0.0

    def positions(bag: Bag, topic: str, msgtype: str) -> np.ndarray[Any, Any]:
        return np.array([list(cast(Any, _TYPESTORE.deserialize_cdr(m.raw, msgtype)).position)
                         for m in bag.messages if m.topic == topic])

    for name, msgtype in ((topic, _JOINT_STATE), (LEADER_POSTURE_TOPIC, _JOINT_STATE)):
        np.testing.assert_allclose(positions(live, name, msgtype), positions(sim, name, msgtype),
                                   rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(_velocities(live, LEADER_POSTURE_TOPIC)["front_steer"]),
                               np.asarray(_velocities(sim, LEADER_POSTURE_TOPIC)["front_steer"]),
                               rtol=0, atol=1e-9)


# --- over DDS --------------------------------------------------------------------------------


def _recontrol(run_dir: Path, follower: str, out: Path, *args: str) -> dict[str, Any]:
    argv = ["recontrol", str(run_dir / "bag"), "--follower", follower, "--out", str(out),
            "--domain-id", str(domain()), *args]
    assert main(argv) == EXIT_OK
    return dict(valid_comparison(out / "comparison.json"))


@pytest.mark.dds
@pytest.mark.timeout(120)
@pytest.mark.parametrize("source", ["live_run", "sim_run"])
@pytest.mark.parametrize("follower", ["follower1", "follower2"])
def test_the_recorded_controller_reproduces_the_recorded_commands(
        source: str, follower: str, request: pytest.FixtureRequest, tmp_path: Path) -> None:
    run_dir: Path = request.getfixturevalue(source)
    out = tmp_path / "recontrol"
    comparison = _recontrol(run_dir, follower, out)
    assert comparison["steps"] == comparison["steps_in_scenario"] == STEPS
    commands = comparison["commands"]
    assert set(commands) == {DRIVE_JOINT[follower], "front_steer"}
    print(f"{source} {follower}: max |new - recorded| " + ", ".join(
        f"{joint} {entry['max_abs_difference']:.3g} rad/s" for joint, entry in commands.items()))
    assert all(entry["max_abs_difference"] <= REPRODUCED for entry in commands.values())
    assert any(entry["max_abs_recorded"] > 0.1 for entry in commands.values())
    metrics = valid_document(run_dir / "metrics.json")["followers"][follower]
    for side in ("recorded", "new"):
        assert comparison[side]["saturation_time_s"] == pytest.approx(
            metrics["saturation_time_s"], abs=1e-9)
        assert comparison[side]["frame_switches"] == metrics["frame_switches"]

    source_bag, new_bag = read_bag(run_dir / "bag"), read_bag(out / "bag")
    for topic in (LEADER_POSTURE_TOPIC, odom_topic(follower), joint_states_topic(follower)):
        assert _raws(new_bag, topic) == _raws(source_bag, topic)
    assert [m.log_ns for m in new_bag.messages if m.topic == cmd_drive_topic(follower)] == [
        k * 10_000_000 for k in range(STEPS)]
    assert len(_raws(new_bag, controller_state_topic(follower))) == STEPS
    assert 0 < len(_raws(new_bag, DIAGNOSTICS_TOPIC)) < STEPS  # at most 10 Hz, and on changes
    assert read_scenario(new_bag).formation == read_scenario(source_bag).formation


@pytest.mark.dds
@pytest.mark.timeout(120)
@pytest.mark.parametrize(("args", "controller"), [
    (["--controller", "front_point"],
     {"name": "front_point", "reference": "feasible",
      "gains": {"k_x": 1.0, "k_y": 4.0, "k_psi": 4.0}}),
    (["--gain", "k0=3.0", "--reference", "eq11"],
     {"name": "cascade", "reference": "eq11", "gains": {"k0": 3.0, "lam": 2.0}}),
])
def test_another_controller_or_gains_runs_to_the_end_and_says_how_far_its_commands_are(
        args: list[str], controller: dict[str, Any], live_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "recontrol"
    comparison = _recontrol(live_run, "follower1", out, *args)
    assert comparison["steps"] == STEPS
    new = comparison["new"]
    assert {key: new[key] for key in ("name", "reference", "gains")} == controller
    assert comparison["recorded"]["name"] == "cascade"
    # What comparison.json says, recomputed from the two bags.
    recorded = _velocities(read_bag(live_run / "bag"), cmd_drive_topic("follower1"))
    answered = _velocities(read_bag(out / "bag"), cmd_drive_topic("follower1"))
    for joint, entry in comparison["commands"].items():
        difference = np.subtract(answered[joint], recorded[joint])
        assert entry["max_abs_difference"] == pytest.approx(np.max(np.abs(difference)))
        assert entry["rms_difference"] == pytest.approx(np.sqrt(np.mean(difference**2)))
    assert max(e["max_abs_difference"] for e in comparison["commands"].values()) > 0.1
    changed = read_scenario(read_bag(out / "bag"))
    spec = changed.formation.followers[0].controller
    assert (spec.name.value, spec.reference.value) == (controller["name"],
                                                         controller["reference"])
    assert changed.formation.followers[1] == _scenario(live_run).formation.followers[1]


@pytest.mark.dds
@pytest.mark.timeout(60)
def test_a_step_the_controller_does_not_answer_fails_the_run_naming_the_step(
        sim_run: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    planned = plan(sim_run / "bag", "follower1")
    leader_odom = {first_stamp_ns(m.raw, "nav_msgs/msg/Odometry"): m.raw
                   for m in read_bag(sim_run / "bag").messages
                   if m.topic == odom_topic("leader")}
    # Step 5's odometry replaced by the leader's of the same stamp: the wrong child frame.
    wrong = leader_odom[planned.steps[5].stamp_ns]
    steps = [*planned.steps[:5], dataclasses.replace(planned.steps[5], odom=wrong),
             *planned.steps[6:10]]
    result = recontrol(dataclasses.replace(planned, steps=tuple(steps)), tmp_path / "out",
                       domain(), step_timeout=2.0)
    assert result.status is Status.FAILED
    err = capfd.readouterr().err
    assert "controller_follower1 did not answer step 5 (t = 0.05 s) within 2 s" in err
    assert "rejected /follower1/odom" in err  # the controller's own log line
    assert processes_naming(str(tmp_path / "out" / "params")) == []
    assert len(_raws(read_bag(tmp_path / "out" / "bag"), cmd_drive_topic("follower1"))) == 5


def _start(bag: Path, out: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "fwds_bringup.cli", "recontrol", str(bag), "--follower",
         "follower1", "--out", str(out), "--domain-id", str(domain())],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ))


def _commands_so_far(out: Path) -> list[int]:
    bag = read_bag(out / "bag")
    return [m.log_ns // 10_000_000 for m in bag.messages if m.topic == cmd_drive_topic(
        "follower1")]


@pytest.mark.dds
@pytest.mark.timeout(120)
def test_ctrl_c_exits_130_with_the_bag_closed_and_the_controller_stopped(
        long_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    process = _start(long_bag, out)
    output = interrupt(process, "driving", 0.3)
    assert process.returncode == 130, output
    assert "stopped by SIGINT" in output
    assert processes_naming(str(out / "params")) == []
    steps = _commands_so_far(out)
    assert 0 < len(steps) < 2001
    assert steps == list(range(len(steps)))
    assert not (out / "comparison.json").exists()


@pytest.mark.dds
@pytest.mark.timeout(120)
def test_a_controller_that_dies_fails_the_run_naming_it(long_bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    process = _start(long_bag, out)
    output = kill_node(process, "driving", 0.3, out / "params" / "controller_follower1.yaml")
    assert process.returncode == EXIT_FAILED, output
    assert "node controller_follower1 was killed by signal 9" in output
    assert 0 < len(_commands_so_far(out)) < 2001

