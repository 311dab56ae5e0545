"""A run served live to Foxglove (``fwds run --live``) over DDS: a WebSocket client that
subscribed before the start gets every message of its topics as the bag records it, at the
bag's log times, and the server's time is the run's sim time; a client subscribed to every
topic that never reads changes neither the bag nor the steps (the run equals the batch run)."""

from __future__ import annotations

import signal
from collections import defaultdict
from pathlib import Path

import pytest

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.bag.reader import read_bag
from fwds_bringup.scenario.scenario import load_scenario
from fwds_kinematics.batch import simulate
from fwds_sim.wire.contract import MARKERS_TOPIC, controller_state_topic, odom_topic
from fwds_sim.wire.time import NS_PER_S
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import assert_postures_equal, start_run, wait_for_line
from tests.support.foxglove_client import Data, connected

pytestmark = pytest.mark.dds

WATCHED = (MARKERS_TOPIC, odom_topic("follower1"), controller_state_topic("follower1"))


@pytest.mark.timeout(180)
def test_a_lockstep_run_served_live_sends_what_its_bag_records_and_a_stalled_client_changes_nothing(
        tmp_path: Path) -> None:
    scenario_file = short_scenario(tmp_path, "default", 4.0)
    out = tmp_path / "run"
    run = start_run(scenario_file, out, "--live", "--live-port", "0", "--no-figures")
    received: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    try:
        said = wait_for_line(run, "live at", 60)[-1]
        url = said.split("live at ")[1].split()[0]
        with connected(url) as reader, connected(url) as stalled:
            stalled.subscribe(*stalled.channels)  # and never reads
            reader.subscribe(*WATCHED)
            while not reader.closed:  # the server closes as the run ends
                got = reader.next(60.0)
                assert got is not None or reader.closed, "nothing for 60 s"
                if isinstance(got, Data):
                    received[reader.subscribed[got.subscription]].append((got.log_ns,
                                                                          got.payload))
            last_time = reader.time_ns
        assert run.wait(timeout=60) == 0
    finally:
        run.kill()
    bag = read_bag(out / "bag")
    for topic in WATCHED:
        recorded = [(m.log_ns, m.raw) for m in bag.messages if m.topic == topic]
        assert sorted(received[topic]) == recorded, topic
    scenario = load_scenario(scenario_file)
    assert last_time == round(scenario.timing.steps * scenario.timing.dt * NS_PER_S)
    batch = simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    assert_postures_equal(batch, read_run(out / "bag"))


@pytest.mark.timeout(180)
def test_foxglove_lists_the_nodes_parameters_sets_one_and_sees_a_refusal_with_its_reason(
        tmp_path: Path) -> None:
    scenario_file = short_scenario(tmp_path, "default", 20.0)
    run = start_run(scenario_file, tmp_path / "run", "--mode", "realtime", "--live",
                    "--live-port", "0", "--no-figures")
    distance = "/controller_follower1.slot.distance"
    try:
        said = wait_for_line(run, "live at", 60)[-1]
        wait_for_line(run, "running", 60)
        with connected(said.split("live at ")[1].split()[0]) as client:
            listed = client.request({"op": "getParameters", "parameterNames": [], "id": "all"},
                                    "parameterValues", 30.0)
            values = {p["name"]: p["value"] for p in listed["parameters"]}
            assert listed["id"] == "all" and values[distance] == 1.9
            assert {"/car_leader", "/leader_driver", "/controller_follower2"} <= {
                name.split(".")[0] for name in values}
            moved = client.request({"op": "setParameters", "id": "move",
                                    "parameters": [{"name": distance, "value": 2.5}]},
                                   "parameterValues", 30.0)
            assert moved["parameters"] == [{"name": distance, "value": 2.5, "type": "float64"}]
            refused = client.request({"op": "setParameters", "id": "bad",
                                      "parameters": [{"name": distance, "value": -1.0}]},
                                     "status", 30.0)
            assert refused["level"] == 2 and "a finite number > 0" in refused["message"]
            again = client.request({"op": "getParameters", "parameterNames": [distance],
                                    "id": "again"}, "parameterValues", 30.0)
            assert [p["value"] for p in again["parameters"]] == [2.5]
        run.send_signal(signal.SIGINT)
        assert run.wait(timeout=60) == 130
    finally:
        run.kill()
