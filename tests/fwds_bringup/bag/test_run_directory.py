"""A run directory names its files in one place; preparing one refuses an earlier run's bag
unless told to overwrite it, and clearing takes what must not pass for the next run's."""

from __future__ import annotations

from pathlib import Path

import pytest

from fwds_bringup.bag.run_directory import RunDirectory
from fwds_kinematics.errors import ConfigError


def test_a_bag_is_the_recording_of_the_directory_it_is_in(tmp_path: Path) -> None:
    run = RunDirectory(tmp_path / "run")
    assert RunDirectory.of_bag(run.bag) == run
    assert run.log("car_leader") == run.logs / "car_leader.log"
    assert {run.bag.parent, run.metrics.parent, run.scenario.parent} == {run.root}


def test_an_earlier_bag_is_refused_unless_overwritten(tmp_path: Path) -> None:
    run = RunDirectory(tmp_path / "run")
    run.prepare(overwrite=False)
    run.bag.mkdir()
    with pytest.raises(ConfigError, match="--overwrite"):
        run.prepare(overwrite=False)
    run.prepare(overwrite=True)
    assert run.root.is_dir() and not run.bag.exists()


def test_clearing_takes_the_results_params_and_logs_and_leaves_the_rest(tmp_path: Path) -> None:
    run = RunDirectory(tmp_path)
    for folder in (run.params, run.logs):
        folder.mkdir()
        (folder / "old").write_text("")
    run.metrics.write_text("{}")
    run.scenario.write_text("kept")
    run.clear_outputs(run.metrics)
    assert not run.metrics.exists() and not run.params.exists() and not run.logs.exists()
    assert run.scenario.read_text() == "kept"
