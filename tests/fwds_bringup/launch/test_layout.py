"""Layouts (pure): which nodes share a process; a layout file places every node once or is
refused naming the file and the field."""

from __future__ import annotations

from pathlib import Path

import pytest

from fwds_bringup.launch.layout import (
    LOCKSTEP_SINGLE_MAX,
    REALTIME_PER_NODE_MAX,
    SINGLE_PROCESS,
    Layout,
    fastest,
    processes,
    read_layout,
)
from fwds_bringup.launch.params import node_specs
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.errors import ConfigError
from fwds_sim.wire.contract import RunMode

SPECS = node_specs(load_scenario(resolve("default")), RunMode.LOCKSTEP)


def _names(layout: Layout | dict[str, list[str]]) -> dict[str, list[str]]:
    return {p.name: [s.name for s in p.nodes] for p in processes(SPECS, layout)}


def test_per_node_is_a_process_per_node_and_single_is_one_for_all() -> None:
    assert _names(Layout.PER_NODE) == {s.name: [s.name] for s in SPECS}
    assert _names(Layout.SINGLE) == {SINGLE_PROCESS: [s.name for s in SPECS]}


def test_per_robot_keeps_a_followers_car_and_controller_and_the_leaders_car_and_driver() -> None:
    assert _names(Layout.PER_ROBOT) == {
        "leader": ["car_leader", "leader_driver"],
        "follower1": ["car_follower1", "controller_follower1"],
        "follower2": ["car_follower2", "controller_follower2"]}


def test_a_layout_file_names_its_processes(tmp_path: Path) -> None:
    path = tmp_path / "layout.yaml"
    path.write_text("processes:\n  cars: [car_leader, car_follower1, car_follower2]\n"
                    "  brains: [leader_driver, controller_follower1, controller_follower2]\n")
    assert _names(read_layout(path, SPECS)) == {
        "cars": ["car_leader", "car_follower1", "car_follower2"],
        "brains": ["leader_driver", "controller_follower1", "controller_follower2"]}


@pytest.mark.parametrize(("text", "field", "found"), [
    ("processes:\n  all: [car_leader, leader_driver, car_follower1, car_follower2,\n"
     "        controller_follower1]\n", "processes", "controller_follower2"),
    ("processes:\n  a: [car_leader, car_leader]\n", "processes.a", "car_leader"),
    ("processes:\n  a: [car_nobody]\n", "processes.a", "car_nobody"),
    ("processes:\n  9a: [car_leader]\n", "processes.9a", "9a"),
    ("processes:\n  a: []\n", "processes.a", "[]"),
    ("nodes: {}\n", "processes", "None"),
    ("processes: [\n", "(file)", ""),
])
def test_a_bad_layout_file_is_refused_naming_the_file_and_field(
        tmp_path: Path, text: str, field: str, found: str) -> None:
    path = tmp_path / "layout.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as refused:
        read_layout(path, SPECS)
    assert refused.value.source == str(path) and refused.value.field == field
    assert found in str(refused.value)


@pytest.mark.parametrize("followers", [1, 2, 5, 20, 50])
def test_the_default_layout_goes_by_the_mode_and_the_formations_size(followers: int) -> None:
    assert fastest(RunMode.LOCKSTEP, followers) is (
        Layout.SINGLE if followers <= LOCKSTEP_SINGLE_MAX else Layout.PER_ROBOT)
    assert fastest(RunMode.REALTIME, followers) is (
        Layout.PER_NODE if followers <= REALTIME_PER_NODE_MAX else Layout.SINGLE)
