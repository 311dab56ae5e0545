"""The ``fwds`` command end to end: exit codes, outputs, messages."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from fwds_bringup.analysis.pipeline import analyse
from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.bag.reader import read_bag
from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, VERBS, build_parser, main
from fwds_bringup.dds.errors import ChildExitedError, RecontrolFailedError, RunError, RunFailedError
from fwds_bringup.verbs import info as info_verb
from fwds_bringup.verbs.common import CONTROLLERS, ENGINES, REALTIME_INPUTS, REFERENCES, RUN_MODES
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.reference import ReferenceKind
from fwds_sim.wire.contract import RunMode
from fwds_sim.wire.qos import RealtimeInputs
from tests.support.bringup_support import assert_same_tree, diverging_scenario, short_scenario
from tests.support.engine_support import FLOOR
from tests.support.metrics_support import valid_document


def test_sim_writes_a_bag_metrics_figure4_and_the_steering_panel(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path, "default", 8.0)
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out)]) == EXIT_OK
    assert (out / "bag" / "metadata.yaml").is_file()
    metrics = valid_document(out / "metrics.json")
    assert metrics["all_converged"] is True
    assert set(metrics["followers"]) == {"follower1", "follower2"}
    for panel in ("a_trajectories", "b_velocities", "c_position_error", "d_heading_error"):
        assert (out / f"fig4{panel}.png").stat().st_size > 1000
    assert (out / "fig_steering.png").stat().st_size > 1000


def test_sim_with_no_figures_writes_the_bag_and_metrics_and_lists_no_figures(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = short_scenario(tmp_path, "straight_line", 0.5)
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out), "--no-figures"]) == EXIT_OK
    assert (out / "bag" / "metadata.yaml").is_file()
    assert valid_document(out / "metrics.json")["followers"]
    assert not list(out.glob("*.png"))
    printed = capsys.readouterr().out
    assert "metrics:" in printed
    assert ".png" not in printed


def test_report_with_no_figures_writes_metrics_and_pages_holding_no_figure(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run_dir = tmp_path / "run"
    assert main(["sim", str(short_scenario(tmp_path, "straight_line", 0.5)), "--out",
                 str(run_dir), "--no-figures"]) == EXIT_OK
    capsys.readouterr()
    out = tmp_path / "report"
    assert main(["report", str(run_dir / "bag"), "--out", str(out), "--no-figures"]) == EXIT_OK
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "report.html",
                                                     "report.md"]
    page = (out / "report.html").read_text(encoding="utf-8")
    assert "follower1" in page
    assert "<img" not in page
    markdown = (out / "report.md").read_text(encoding="utf-8")
    assert "![" not in markdown
    # No figure section, not even an empty heading: the bag's are the tables only.
    assert [line for line in markdown.splitlines() if line.startswith("## ")] == [
        "## Bags", "## Metrics"]
    printed = capsys.readouterr().out
    assert "report.html" in printed
    assert ".png" not in printed


def test_the_analysis_of_a_run_over_dds_draws_no_figures_when_told_not_to(
        tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    assert main(["sim", str(short_scenario(tmp_path, "straight_line", 0.5)), "--out",
                 str(run_dir), "--no-figures"]) == EXIT_OK
    out = tmp_path / "analysed"
    summary = analyse(run_dir / "bag", out, 0.05, figures=False)
    assert summary.figures == []
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]
    assert build_parser(["run"]).parse_args(
        ["run", "default", "--out", str(out), "--no-figures"]).figures is False


def test_the_verbs_choice_lists_are_the_values_of_the_enums_they_name() -> None:
    assert tuple(name.value for name in ControllerName) == CONTROLLERS
    assert tuple(mode.value for mode in RunMode) == RUN_MODES
    assert RUN_MODES[0] == RunMode.LOCKSTEP.value  # fwds run's default
    assert tuple(kind.value for kind in ReferenceKind) == REFERENCES
    assert set(ENGINES) == {engine.value for engine in Engine}
    assert ENGINES[0] == DEFAULT_ENGINE.value  # fwds sim's default
    assert tuple(reading.value for reading in RealtimeInputs) == REALTIME_INPUTS


def _decoded(bag: Path) -> list[tuple[str, int, object]]:
    """Every message of ``bag`` as (topic, log time, decoded message)."""
    read = read_bag(bag)
    types = {t.name: t.msgtype for t in read.topics}
    return [(m.topic, m.log_ns, TYPESTORE.deserialize_cdr(m.raw, types[m.topic]))
            for m in read.messages]


@pytest.mark.engines
def test_sim_on_either_engine_writes_bags_and_metrics_equal_within_the_engines_promise(
        tmp_path: Path) -> None:
    # The default scenario's loop is stable: its promise is the floor (engine_support).
    scenario = short_scenario(tmp_path, "default", 2.0)
    runs = {}
    for engine in ("numba", "numpy"):
        out = tmp_path / engine
        assert main(["sim", str(scenario), "--out", str(out), "--engine", engine,
                     "--no-figures"]) == EXIT_OK
        runs[engine] = out
    assert_same_tree(_decoded(runs["numba"] / "bag"), _decoded(runs["numpy"] / "bag"),
                     "bag", tolerance=FLOOR)
    assert_same_tree(json.loads((runs["numba"] / "metrics.json").read_text()),
                     json.loads((runs["numpy"] / "metrics.json").read_text()),
                     "metrics", tolerance=FLOOR)


def test_sim_on_one_engine_writes_the_same_bytes_run_after_run(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path, "default", 2.0)
    for run in ("first", "second"):
        assert main(["sim", str(scenario), "--out", str(tmp_path / run),
                     "--no-figures"]) == EXIT_OK
    for name in ("bag/bag.mcap", "metrics.json"):
        assert (tmp_path / "first" / name).read_bytes() == (
            tmp_path / "second" / name).read_bytes()


def test_sim_refuses_an_engine_it_does_not_have(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["sim", "default", "--out", "unused", "--engine", "jax"])
    assert exit_info.value.code == EXIT_BAD_INPUT
    assert "--engine" in capsys.readouterr().err


def test_sim_refuses_to_overwrite_a_bag_unless_told(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    scenario = short_scenario(tmp_path, "straight_line", 0.5)
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out), "--no-figures"]) == EXIT_OK
    assert main(["sim", str(scenario), "--out", str(out), "--no-figures"]) == EXIT_BAD_INPUT
    assert "--overwrite" in capsys.readouterr().err
    assert main(["sim", str(scenario), "--out", str(out), "--overwrite",
                 "--no-figures"]) == EXIT_OK


def test_a_diverging_follower_makes_sim_exit_1(tmp_path: Path) -> None:
    scenario = diverging_scenario(tmp_path)
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out), "--controller", "paper",
                 "--no-figures"]) == EXIT_FAILED
    assert valid_document(out / "metrics.json")["any_diverged"] is True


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
    result = subprocess.run([str(wrapper), "scenario", "list"], capture_output=True, text=True,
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
    assert main(["sim", str(scenario), "--out", str(tmp_path / "run"),
                 "--no-figures"]) == EXIT_OK
    err = capsys.readouterr().err
    assert "follower1: target path turns inside the follower's minimum turning radius" in err
    assert "follower2" not in err


def test_fwds_help_says_what_the_tool_does_its_verbs_outputs_and_exit_codes(
    capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exited:
        main(["--help"])
    assert exited.value.code == EXIT_OK
    out = capsys.readouterr().out
    for words in ("formation control", "FWDS", "ROS 2 DDS", "rosbag2", "MCAP", "metrics.json",
                  "bag/", ".png", "exit codes:", "130"):
        assert words in out
    for name, verb in VERBS.items():
        assert re.search(rf"^  {name} +{re.escape(verb.HELP)}$", out, re.MULTILINE), name


def test_every_verbs_help_line_is_short() -> None:
    assert all(len(verb.HELP) <= 64 for verb in VERBS.values())


def test_a_verbs_help_shows_its_own_options(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["sim", "--help"])
    assert "--controller {paper,backstepping,cascade,front_point,mpc}" in capsys.readouterr().out


def test_the_full_parser_knows_every_verbs_options() -> None:
    args = build_parser().parse_args(["replay", "b.mcap", "--rate", "2", "--remap", "/a:=/b"])
    assert (args.rate, args.remap) == (2.0, [("/a", "/b")])


def _raise(error: BaseException) -> Callable[[argparse.Namespace], int]:
    def verb_main(args: argparse.Namespace) -> int:
        raise error
    return verb_main


@pytest.mark.parametrize(("error", "code", "prefix"), [
    (ConfigError("s.yaml", "timing.dt", "a finite number > 0", -1), EXIT_BAD_INPUT, "error"),
    (BagError(Path("b.mcap"), "damaged"), EXIT_BAD_INPUT, "error"),
    (RunFailedError("the start gate did not open"), EXIT_FAILED, "failed"),
    (RecontrolFailedError("no answer to step 5"), EXIT_FAILED, "failed"),
    (ChildExitedError("car_leader", -9, Path("car_leader.log"), "last line"), EXIT_FAILED,
     "failed"),
], ids=lambda value: type(value).__name__ if isinstance(value, Exception) else None)
def test_main_turns_each_layers_error_into_its_exit_code_and_message(
    error: Exception, code: int, prefix: str, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(info_verb, "main", _raise(error))
    assert main(["info", "b.mcap"]) == code
    assert capsys.readouterr().err == f"fwds: {prefix}: {error}\n"


def test_ctrl_c_in_any_verb_exits_130(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(info_verb, "main", _raise(KeyboardInterrupt()))
    assert main(["info", "b.mcap"]) == 130


def test_every_run_failure_is_a_run_error_and_says_how_a_node_ended() -> None:
    killed = ChildExitedError("car_leader", -9, Path("car_leader.log"), "last line")
    assert isinstance(killed, RunError)
    assert issubclass(RunFailedError, RunError) and issubclass(RecontrolFailedError, RunError)
    assert "was killed by signal 9" in str(killed) and str(killed).endswith("last line")
    assert "exited with code 3" in str(ChildExitedError("c", 3, Path("c.log"), ""))


def test_sim_says_which_samples_its_metrics_passed_over_and_why(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # delayed_link: follower1 hears the leader 200 ms late, so it has no target before then.
    scenario = short_scenario(tmp_path, "delayed_link", 1.0)
    assert main(["sim", str(scenario), "--out", str(tmp_path / "run"), "--no-figures"]) == (
        EXIT_OK)
    notes = [line for line in capsys.readouterr().err.splitlines()
             if line.startswith("fwds: note: follower1: 20 samples of position_error_m")]
    assert len(notes) == 1
    assert "/follower1/controller_state" in notes[0] and "before the first leader posture" in (
        notes[0]) and "from 0.00 to 0.19 s" in notes[0]
