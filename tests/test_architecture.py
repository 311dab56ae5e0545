"""The layers as a contract: import-linter's contracts (pyproject.toml) hold, the ROS message
packages they forbid are all there are, the analysis path loads no ROS library when it runs on
a real bag, and a test not marked ``dds`` cannot start DDS."""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import grimp
import pytest

from tests.support.bringup_support import run_sim
from tests.support.dds_guard import UnmarkedDdsError

if TYPE_CHECKING:
    from tests.support.ros_support import RosDomain

ROOT = Path(__file__).resolve().parents[1]
_CONFIG: dict[str, Any] = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"][
    "importlinter"]


def _is_ros(top_level: str) -> bool:
    """rclpy or a ROS interface package (the generated messages need rclpy's C types)."""
    return top_level == "rclpy" or top_level.endswith(("_msgs", "_interfaces"))


def test_the_import_contracts_of_pyproject_toml_are_kept() -> None:
    # lint-imports has no `python -m` entry point; its console script is this function.
    done = subprocess.run(
        [sys.executable, "-c", "from importlinter.cli import lint_imports_command as c; c()",
         "--no-cache", "--no-logo"], cwd=ROOT, capture_output=True, text=True, timeout=120,
        check=False)
    assert done.returncode == 0, done.stdout + done.stderr


def test_every_ros_package_the_code_imports_is_forbidden_wherever_ros_is() -> None:
    # import-linter wildcards match whole names only, so the contracts list the packages.
    graph = grimp.build_graph(*_CONFIG["root_packages"], include_external_packages=True)
    imported = {module for module in graph.modules
                if "." not in module and graph.is_module_squashed(module) and _is_ros(module)}
    assert "rclpy" in imported and "std_msgs" in imported  # the graph did see the ROS code
    for contract in _CONFIG["contracts"]:
        forbidden = set(contract.get("forbidden_modules", ()))
        if "rclpy" in forbidden:
            assert imported <= forbidden, f"{contract['name']}: add {imported - forbidden}"


# Runs the verb in a fresh interpreter (argv[2:]; "execute-one-run" for the reproduction) and
# writes the exit code and the ROS modules then loaded to argv[1] as JSON.
_DRIVER = """
import json, sys
from fwds_bringup import cli
argv = sys.argv[2:]
if argv == ["execute-one-run"]:
    # `fwds reproduce` takes minutes: its verb's imports and one run of its own, one second long.
    from fwds_bringup.reproduction import runner
    from fwds_bringup.reproduction.facts import EXPERIMENT, RunSpec
    import fwds_bringup.verbs.reproduce
    run = runner.execute(RunSpec(EXPERIMENT, None, 1.0))
    code = 0 if run.data.followers else 1
else:
    code = cli.main(argv)
ros = sorted(m for m in sys.modules
             if m.split(".")[0] == "rclpy" or m.split(".")[0].endswith(("_msgs", "_interfaces")))
with open(sys.argv[1], "w") as out:
    json.dump({"exit": code, "ros": ros}, out)
"""


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sim(tmp_path_factory.mktemp("architecture"), "straight_line", 1.0)


# `fwds sim` takes the reproduction's path (a batch run, its bag, its analysis), checked there.
@pytest.mark.parametrize("verb", [
    "info", pytest.param("report", marks=pytest.mark.slow),  # seconds in a fresh interpreter
    pytest.param("reproduce", marks=pytest.mark.slow)])
def test_the_analysis_verbs_on_a_real_bag_load_neither_rclpy_nor_a_message_package(
        verb: str, sim_dir: Path, tmp_path: Path) -> None:
    argv = {"info": ["info", str(sim_dir / "bag")],
            "report": ["report", str(sim_dir / "bag"), "--out", str(tmp_path / "report")],
            "reproduce": ["execute-one-run"]}[verb]
    result = tmp_path / "result.json"
    done = subprocess.run([sys.executable, "-c", _DRIVER, str(result), *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0 and result.exists(), done.stdout + done.stderr
    outcome = json.loads(result.read_text())
    assert outcome == {"exit": 0, "ros": []}, done.stdout + done.stderr


def test_an_unmarked_test_can_neither_initialise_rclpy_nor_use_the_dds_helpers() -> None:
    from rclpy.context import Context

    from tests.support.dds_support import domain
    from tests.support.ros_support import open_domain

    context = Context()
    with pytest.raises(UnmarkedDdsError, match=r"not marked @pytest\.mark\.dds"):
        context.init()
    assert not context.ok()
    for start in (domain, open_domain):
        with pytest.raises(UnmarkedDdsError, match=r"test_architecture\.py::"):
            start()


@pytest.mark.dds
def test_a_test_marked_dds_gets_its_domain_and_context(ros_domain: RosDomain) -> None:
    assert ros_domain.context.ok()
