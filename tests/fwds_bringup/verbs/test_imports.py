"""What each verb loads: ``fwds --help`` and argument errors none of numpy, matplotlib, scipy
or rclpy; ``fwds scenario list`` not the analysis; ``--no-figures`` no matplotlib; ``info``,
``report`` and ``reproduce`` never rclpy nor a message package."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import pytest

from tests.support.bringup_support import run_sim, short_scenario

# Runs ``main`` on each argv in a fresh interpreter, then prints the modules loaded.
_PROBE = """
import json, sys
from fwds_bringup.cli import main
for argv in json.loads(sys.argv[1]):
    try:
        main(argv)
    except SystemExit:
        pass
print(json.dumps(sorted(sys.modules)))
"""

_HEAVY = {"numpy", "matplotlib", "scipy", "rclpy", "yaml", "rosbags", "mcap"}


def _modules(*argvs: Sequence[str]) -> set[str]:
    """Every module loaded by ``fwds`` run on each of ``argvs`` in turn, in one interpreter."""
    result = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(argvs)],
                            capture_output=True, text=True, check=True, timeout=120)
    return set(json.loads(result.stdout.splitlines()[-1]))


def _loaded(*argvs: Sequence[str]) -> set[str]:
    """The top-level packages of :func:`_modules`."""
    return {name.split(".")[0] for name in _modules(*argvs)}


def _ros(modules: set[str]) -> set[str]:
    return {m for m in modules if m == "rclpy" or m.endswith("_msgs")
            or m in {"builtin_interfaces", "rcl_interfaces"}}


def test_help_and_a_mistyped_verb_load_neither_numpy_matplotlib_scipy_nor_rclpy() -> None:
    loaded = _loaded(["--help"], ["infoo"], [])
    assert loaded.isdisjoint(_HEAVY)


def test_only_the_verbs_a_daemon_serves_load_its_client() -> None:
    assert "fwds_bringup.daemon.client" not in _modules(["--help"], ["scenario", "list"],
                                                         ["daemon", "--help"])
    assert "fwds_bringup.daemon.client" in _modules(["info", "--help"])


def test_argument_errors_of_the_verbs_load_neither_numpy_matplotlib_scipy_nor_rclpy() -> None:
    loaded = _loaded(["sim"], ["sim", "x", "--out", "y", "--controller", "nope"],
                     ["run", "x", "--out", "y", "--mode", "nope"], ["report"],
                     ["run", "x", "--out", "y", "--controller", "nope"], ["sim", "--help"])
    assert loaded.isdisjoint(_HEAVY)


def test_scenario_list_loads_no_analysis_matplotlib_scipy_nor_rclpy() -> None:
    modules = _modules(["scenario", "list"])
    assert not {m for m in modules if m.startswith("fwds_bringup.analysis")}
    assert {m.split(".")[0] for m in modules}.isdisjoint({"matplotlib", "scipy", "rclpy"})
    assert "fwds_bringup.scenario.shipped" in modules  # it did list the scenarios


def test_info_on_a_bag_loads_neither_numpy_matplotlib_nor_rosbags(tmp_path: Path) -> None:
    bag = run_sim(tmp_path, "straight_line", 0.2) / "bag"
    loaded = _loaded(["info", str(bag)])
    assert {"yaml", "mcap"} <= loaded  # it did read the metadata and the MCAP file's summary
    assert loaded.isdisjoint({"numpy", "matplotlib", "scipy", "rclpy", "rosbags"})


@pytest.mark.slow  # whole verbs in a fresh interpreter: seconds
def test_sim_and_report_without_figures_do_not_load_matplotlib(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path, "straight_line", 0.5)
    run_dir, out = tmp_path / "run", tmp_path / "report"
    modules = _modules(["sim", str(scenario), "--out", str(run_dir), "--no-figures"],
                       ["report", str(run_dir / "bag"), "--out", str(out), "--no-figures"])
    assert (out / "report.html").is_file()
    assert "fwds_bringup.analysis.report_page" in modules
    assert "matplotlib" not in {m.split(".")[0] for m in modules}


@pytest.mark.slow  # whole verbs in a fresh interpreter: seconds
def test_recontrol_refuses_a_bad_bag_before_rclpy_and_a_dry_run_loads_it_as_the_probe_sees(
        tmp_path: Path) -> None:
    garbage = tmp_path / "x.mcap"
    garbage.write_bytes(b"garbage")
    loaded = _loaded(["recontrol", str(garbage), "--follower", "f", "--out", str(tmp_path)])
    assert not _ros(loaded)  # its plan reads the bag first
    assert "rclpy" in _ros(_loaded(["run", "default", "--dry-run", "--out", str(tmp_path / "r")]))
