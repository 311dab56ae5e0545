"""``fwds run`` with imperfect posture links: a link node per impaired follower over DDS.

Lockstep with every impairment kind on, on the posture and the command links, equals the batch
run (trajectories to 1e-9 m, the link metrics exactly) and records both sides of each link; in
realtime a 2 s outage is stale input, a stop and a re-convergence, and a delayed link delays by
the wall clock.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.bag.format import diagnostics
from fwds_bringup.cli import EXIT_OK, main
from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.scenario import load_scenario
from fwds_kinematics.batch import simulate
from fwds_kinematics.leader_input import STALE_TIMEOUT, STOP_TIME
from fwds_kinematics.link import Fate, Link
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    Mode,
    RunMode,
    car_status_name,
    command_link_status_topic,
    delivered_command_topic,
    delivered_posture_topic,
    link_status_topic,
)
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import assert_postures_equal, domain, finish, start_run
from tests.support.metrics_support import valid_document

pytestmark = pytest.mark.dds  # every test runs fwds run

EVERY_IMPAIRMENT = {
    "followers": {
        "follower1": {
            "posture": {
                "delay": 0.05, "jitter": {"kind": "normal", "scale": 0.02, "bound": 0.06},
                "duplicate": 0.2, "reorder": {"probability": 0.2, "delay": 0.04},
                "corrupt": {"probability": 0.1, "kind": "nan"}, "seed": 3},
            "command": {
                "loss": 0.2, "bursts": {"p": 0.05, "r": 0.3}, "outages": [[2.0, 2.7]],
                "corrupt": {"probability": 0.1, "kind": "bits"}, "seed": 5}},
        "follower2": {
            "posture": {
                "loss": 0.2, "bursts": {"p": 0.05, "r": 0.3}, "outages": [[1.0, 1.8]],
                "corrupt": {"probability": 0.1, "kind": "bits"}, "seed": 4},
            "command": {
                "delay": 0.02, "jitter": {"kind": "exponential", "scale": 0.01, "bound": 0.05},
                "duplicate": 0.2, "reorder": {"probability": 0.2, "delay": 0.03},
                "corrupt": {"probability": 0.1, "kind": "nan"}, "seed": 6}},
    },
    "prediction": {"kind": "model", "horizon": 0.3},
}


@pytest.mark.timeout(150)
def test_lockstep_with_every_impairment_equals_the_batch_run_and_keeps_both_sides(
        tmp_path: Path) -> None:
    path = short_scenario(tmp_path, "default", 4.0, links=EVERY_IMPAIRMENT)
    scenario = load_scenario(path)
    result = run(scenario, RunOptions(tmp_path / "run", RunMode.LOCKSTEP, domain(), figures=False))
    assert result.status is Status.OK

    batch = simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    recorded = read_run(tmp_path / "run" / "bag")
    assert_postures_equal(batch, recorded)
    # Every kind of impairment happened (the model's own counts over the run's postures).
    steps = scenario.timing.steps + 1
    fates = {}
    for i, follower in enumerate(batch.followers):
        link = Link(scenario.links.of(follower.car.name), i)
        outcomes = [link.send(k * scenario.timing.dt) for k in range(steps)]
        fates[follower.car.name] = (link.fates, outcomes)
    first, second = batch.followers
    assert first.link is not None and second.link is not None
    assert first.link.duplicates[-1] > 0 and first.link.out_of_order[-1] > 0
    assert first.link.corrupted[-1] > 0 and second.link.corrupted[-1] > 0
    assert any(o.held_back for o in fates["follower1"][1])
    assert fates["follower2"][0][Fate.LOST] > 0 and fates["follower2"][0][Fate.OUTAGE] > 0
    assert second.link.stale.any()  # the outage outlasts the stale timeout
    commands = [f.command_link for f in batch.followers]
    assert commands[0] is not None and commands[1] is not None
    assert commands[0].stale.any() and commands[0].corrupted[-1] > 0  # the car timed out
    assert commands[1].duplicates[-1] > 0 and commands[1].out_of_order[-1] > 0

    # The bag keeps both sides: every posture sent, every copy delivered (none due after the
    # last step), and each link's status per posture.
    with Reader(tmp_path / "run" / "bag") as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts[LEADER_POSTURE_TOPIC] == steps
    for follower in batch.followers:
        name = follower.car.name
        assert follower.link is not None
        assert counts[delivered_posture_topic(name)] == len(follower.link.deliveries)
        assert counts[link_status_topic(name)] == steps
        assert follower.command_link is not None
        assert counts[delivered_command_topic(name)] == len(follower.command_link.deliveries)
        assert counts[command_link_status_topic(name)] == steps

    # The metrics of `fwds sim` of the same scenario: the link entries exactly.
    assert main(["sim", str(path), "--out", str(tmp_path / "sim"), "--no-figures"]) == EXIT_OK
    over_dds = valid_document(tmp_path / "run" / "metrics.json")
    in_batch = valid_document(tmp_path / "sim" / "metrics.json")
    for name in ("follower1", "follower2"):
        dds_link, batch_link = over_dds["followers"][name]["link"], in_batch["followers"][name][
            "link"]
        assert {k: v for k, v in dds_link.items() if "slot_error" not in k} == {
            k: v for k, v in batch_link.items() if "slot_error" not in k}
        assert dds_link["rejected"] > 0 and dds_link["stale_time_s"] >= 0.0
        assert dds_link["rms_slot_error_m"] == pytest.approx(batch_link["rms_slot_error_m"],
                                                             abs=1e-9)
        dds_command = over_dds["followers"][name]["command_link"]
        assert dds_command == in_batch["followers"][name]["command_link"]
        assert dds_command["rejected"] > 0

    # Each car status describes the same step in both bags (a timed-out command included).
    live, simulated = (_car_statuses(tmp_path / where / "bag") for where in ("run", "sim"))
    assert simulated.keys() <= live.keys()
    assert {key: live[key] for key in simulated} == simulated
    assert any(values["message"] == "command timeout: stopped" for values in simulated.values())


def _car_statuses(bag: Path) -> dict[tuple[str, int], dict[str, str]]:
    """Each car status in ``bag`` by (name, stamp): its level, message and values (the last
    of a stamp where a live car sent two)."""
    names = {car_status_name(robot) for robot in ("leader", "follower1", "follower2")}
    found: dict[tuple[str, int], dict[str, str]] = {}
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.topic == DIAGNOSTICS_TOPIC]
        for _, _, raw in reader.messages(connections=wanted):
            stamp_ns, statuses = diagnostics(bytes(raw))
            for status in statuses:
                if status.name in names:
                    found[status.name, stamp_ns] = {"level": str(status.level),
                                                    "message": status.message,
                                                    **dict(status.values)}
    return found


def _realtime_scenario(folder: Path) -> Path:
    links = {"followers": {"follower1": {"posture": {"outages": [[4.0, 6.0]]}},
                           "follower2": {"posture": {"delay": 0.15},
                                         "command": {"delay": 0.03}}}}
    return short_scenario(folder, "default", 12.0, links=links)


@pytest.mark.timeout(150)
def test_a_realtime_outage_is_stale_input_a_stop_and_a_reconvergence_and_delays_delay(
        tmp_path: Path) -> None:
    out = tmp_path / "run"
    process = start_run(_realtime_scenario(tmp_path), out, "--mode", "realtime",
                        "--no-figures")
    output = finish(process, timeout=120)
    assert process.returncode == 0, output
    run_data = read_run(out / "bag")
    status = run_data.followers["follower1"]
    # Stale before its first posture is in (when depends on how soon its link node started: up
    # to a second on a busy machine), then for the outage only.
    answered = np.arange(status.time.size) >= np.flatnonzero(np.isfinite(status.posture_age))[0]
    stale = np.array([mode == Mode.STALE_INPUT for mode in status.mode]) & answered
    assert stale.any(), output
    first = float(status.time[stale][0])
    # Stale once no posture has come for the timeout (a controller tick late at most).
    assert 4.0 + STALE_TIMEOUT - 0.05 <= first <= 4.0 + STALE_TIMEOUT + 0.1
    last = float(status.time[stale][-1])
    assert 5.9 <= last <= 6.2  # tracking again at the first posture after the outage
    robot = run_data.robots["follower1"]
    stopped = (robot.time > first + STOP_TIME + 0.1) & (robot.time < 6.0)
    assert np.abs(robot.speed[stopped]).max() < 0.02
    # The others go on: follower2 (a 150 ms link) never stale once its first posture is in
    # (when depends on how soon its link node started: up to a second on a busy machine).
    other = run_data.followers["follower2"]
    first_in = np.flatnonzero(np.isfinite(other.posture_age))[0]
    assert Mode.STALE_INPUT not in other.mode[first_in:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["followers"]["follower1"]["converged"] is True  # re-converged by the end
    assert status.position_error[-1] < yaml.safe_load(
        (tmp_path / "default.yaml").read_text())["convergence_threshold"]
    # Delayed on the wall clock: the posture follower2 used was 150 ms old and a little more.
    age = metrics["followers"]["follower2"]["link"]["posture_age_p50_s"]
    assert 0.15 <= age <= 0.19, age
    # Its commands 30 ms late on top of the controller's own latency.
    command = metrics["followers"]["follower2"]["command_link"]
    assert 0.03 <= command["delay_p50_s"] <= 0.08, command
    # Nothing lost; the last few still on their way when the run ended.
    assert command["lost"] == 0 and command["in_flight"] <= 5, command
    assert command["delivered"] == command["sent"] - command["in_flight"]
