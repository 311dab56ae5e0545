"""``fwds run --layout``: several nodes in one process. Lockstep equals the batch run in every
layout; a process that dies fails the run naming every node it hosted; Ctrl-C leaves a
complete bag."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.cli import EXIT_BAD_INPUT, main
from fwds_bringup.scenario.scenario import load_scenario
from fwds_kinematics.batch import simulate
from fwds_sim.wire.contract import odom_topic
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import (
    assert_postures_equal,
    finish,
    interrupt,
    kill_node,
    processes_naming,
    read_with_rosbags,
    start_run,
)

pytestmark = pytest.mark.dds

LAYOUT_FILE = """processes:
  cars: [car_leader, car_follower1, car_follower2]
  brains: [leader_driver, controller_follower1, controller_follower2]
"""


@pytest.mark.timeout(150)
@pytest.mark.parametrize(("layout", "engine"), [
    ("per-robot", "numba"), ("single", "numba"), ("file", "numba"), ("single", "numpy")])
def test_lockstep_in_every_layout_on_either_engine_equals_the_batch_run(
        tmp_path: Path, layout: str, engine: str) -> None:
    path = short_scenario(tmp_path, "default", 2.0)
    if layout == "file":
        (tmp_path / "layout.yaml").write_text(LAYOUT_FILE)
        layout = str(tmp_path / "layout.yaml")
    out = tmp_path / "run"
    process = start_run(path, out, "--layout", layout, "--engine", engine, "--no-figures")
    output = finish(process, timeout=120)
    assert process.returncode == 0, output
    for node in ("car_follower1", "controller_follower1"):
        assert f"engine: '{engine}'" in (out / "params" / f"{node}.yaml").read_text()
    scenario = load_scenario(path)
    assert_postures_equal(simulate(scenario.formation, scenario.initial, scenario.timing),
                          read_run(out / "bag"))
    logs = sorted(p.stem for p in (out / "logs").iterdir())
    assert logs == {"per-robot": ["follower1", "follower2", "leader"], "single": ["nodes"]}.get(
        layout, ["brains", "cars"])


@pytest.mark.timeout(90)
def test_a_process_that_dies_fails_the_run_naming_every_node_it_hosted(tmp_path: Path) -> None:
    out = tmp_path / "run"
    process = start_run(short_scenario(tmp_path, "default", 120.0), out, "--layout",
                        "per-robot")
    # The process started with car_follower2's params file: the one hosting it.
    output = kill_node(process, "nodes ready", 1.0, out / "params" / "car_follower2.yaml")
    assert process.returncode == 1, output
    assert ("process follower2 (nodes car_follower2, controller_follower2) was killed by "
            "signal 9") in output
    assert processes_naming(str(out / "params")) == []
    assert len(read_with_rosbags(out / "bag").stamps[odom_topic("follower1")]) > 10


@pytest.mark.timeout(90)
def test_ctrl_c_in_the_single_layout_leaves_a_complete_bag(tmp_path: Path) -> None:
    out = tmp_path / "run"
    process = start_run(short_scenario(tmp_path, "default", 120.0), out, "--layout", "single")
    output = interrupt(process, "nodes ready", 1.5)
    assert process.returncode == 128 + signal.SIGINT, output
    assert processes_naming(str(out / "params")) == []
    contents = read_with_rosbags(out / "bag")
    assert len(contents.stamps[odom_topic("follower2")]) > 10


@pytest.mark.parametrize(("args", "named"), [
    (["--layout", "per-robot", "--hosts", "per-robot"], "--layout"),
    (["--layout", "missing.yaml"], "missing.yaml"),
])
def test_a_bad_layout_exits_2_naming_it(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        args: list[str], named: str) -> None:
    scenario = short_scenario(tmp_path, "default", 1.0)
    assert main(["run", str(scenario), "--out", str(tmp_path / "run"), *args]) == EXIT_BAD_INPUT
    assert named in capsys.readouterr().err
