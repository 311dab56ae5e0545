"""The ``fwds`` command end to end: exit codes, outputs, messages."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
import yaml

from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, main
from tests.support.bringup_support import diverging_scenario, short_scenario


def test_sim_writes_a_bag_metrics_figure4_and_the_steering_panel(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path, "default", 8.0)
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out)]) == EXIT_OK
    assert (out / "bag" / "metadata.yaml").is_file()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["all_converged"] is True
    assert set(metrics["followers"]) == {"follower1", "follower2"}
    for panel in ("a_trajectories", "b_velocities", "c_position_error", "d_heading_error"):
        assert (out / f"fig4{panel}.png").stat().st_size > 1000
    assert (out / "fig_steering.png").stat().st_size > 1000


def test_sim_refuses_to_overwrite_a_bag_unless_told(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    scenario = short_scenario(tmp_path, "straight_line", 0.5)
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out)]) == EXIT_OK
    assert main(["sim", str(scenario), "--out", str(out)]) == EXIT_BAD_INPUT
    assert "--overwrite" in capsys.readouterr().err
    assert main(["sim", str(scenario), "--out", str(out), "--overwrite"]) == EXIT_OK


def test_a_diverging_follower_makes_sim_exit_1(tmp_path: Path) -> None:
    scenario = diverging_scenario(tmp_path)
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out), "--controller", "paper"]) == EXIT_FAILED
    assert json.loads((out / "metrics.json").read_text())["any_diverged"] is True


def test_a_bad_scenario_exits_2_naming_file_and_field(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    scenario = short_scenario(tmp_path, "default", 1.0)
    document = yaml.safe_load(scenario.read_text())
    document["defaults"]["wheelbase"] = -1
    scenario.write_text(yaml.safe_dump(document))
    assert main(["sim", str(scenario), "--out", str(tmp_path / "run")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert str(scenario) in err
    assert "defaults.wheelbase" in err
    assert "> 0" in err


def test_the_fwds_wrapper_at_the_root_lists_the_shipped_scenarios() -> None:
    wrapper = Path(__file__).resolve().parents[2] / "fwds"
    result = subprocess.run([str(wrapper), "scenarios"], capture_output=True, text=True,
                            check=False, timeout=60)
    assert result.returncode == EXIT_OK
    assert "paper_experiment" in result.stdout.split()


def test_sim_warns_when_a_target_turns_inside_the_followers_turning_radius(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = short_scenario(tmp_path, "circle_1m", 2.0)
    document = yaml.safe_load(scenario.read_text())
    document["robots"]["follower1"]["slot"]["distance"] = 0.6
    scenario.write_text(yaml.safe_dump(document))
    assert main(["sim", str(scenario), "--out", str(tmp_path / "run")]) == EXIT_OK
    err = capsys.readouterr().err
    assert "follower1: target path turns inside the follower's minimum turning radius" in err
    assert "follower2" not in err
