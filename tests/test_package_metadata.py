"""The packages' metadata says what their code imports: each package.xml declares exactly the
packages its modules import (and the ROS interface packages whose message types they name),
requirements.txt pins every distribution the code imports, and requirements-dev.txt the ones
only the tests and benchmarks import."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("fwds_kinematics", "fwds_sim", "fwds_controller", "fwds_bringup")

ROSDEP_KEYS = {"numpy": "python3-numpy", "numba": "python3-numba", "yaml": "python3-yaml",
               "matplotlib": "python3-matplotlib", "jinja2": "python3-jinja2",
               "markupsafe": "python3-markupsafe", "mcap": "python3-mcap",
               "rosbags": "python3-rosbags", "rclpy": "rclpy",
               "scipy": "python3-scipy", "daqp": "python3-daqp-pip",
               "casadi": "python3-casadi-pip",
               "shapely": "python3-shapely", "foxglove": "python3-foxglove-sdk-pip",
               "pyarrow": "python3-pyarrow", "dask": "python3-dask"}
"""The package.xml key of each third-party module a package may import (rosdep's names)."""

DISTRIBUTIONS = {"numpy": "numpy", "numba": "numba", "yaml": "PyYAML",
                 "matplotlib": "matplotlib", "jinja2": "Jinja2", "markupsafe": "MarkupSafe",
                 "mcap": "mcap", "rosbags": "rosbags", "rclpy": "ros-jazzy-rclpy",
                 "scipy": "scipy", "daqp": "daqp", "casadi": "casadi", "shapely": "shapely",
                 "jsonschema": "jsonschema", "mcap_ros2": "mcap-ros2-support",
                 "pytest": "pytest", "hypothesis": "hypothesis", "grimp": "grimp",
                 "foxglove": "foxglove-sdk", "websockets": "websockets",
                 "playwright": "playwright", "pyarrow": "pyarrow", "dask": "dask"}
"""The PyPI distribution of each third-party module the code or the tests import."""

INTERFACE = re.compile(r"^(?:[a-z_]+_msgs|[a-z_]+_interfaces)$")
MESSAGE_TYPE = re.compile(r"[\"']([a-z_]+_(?:msgs|interfaces))/(?:msg|srv)/[A-Z]\w*")
NODE_MODULE = re.compile(r"[\"'](fwds_[a-z]+)\.[a-z_]+_node[\"']")
"""A node's module named to start it in a process (``"fwds_sim.car_node"``)."""


def _modules(folder: Path) -> set[str]:
    """The top-level modules the Python files under ``folder`` import, anywhere in them, the
    interface packages whose message types they name by string, and the packages whose nodes
    they start."""
    found: set[str] = set()
    for path in folder.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                found.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
        found.update(MESSAGE_TYPE.findall(text))
        found.update(NODE_MODULE.findall(text))
    return {m for m in found if m not in sys.stdlib_module_names and m != "__future__"}


def _declared(package: str) -> set[str]:
    text = (ROOT / "src" / package / "package.xml").read_text(encoding="utf-8")
    return set(re.findall(r"<exec_depend>\s*([\w-]+)\s*</exec_depend>", text))


def _pinned(requirements: str) -> set[str]:
    names = set()
    for line in (ROOT / requirements).read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line and not line.startswith("-"):
            names.add(re.split(r"[\[=<>~!;\s]", line, maxsplit=1)[0])
    return names


def _third_party(modules: set[str]) -> set[str]:
    return {m for m in modules if m not in PACKAGES and not INTERFACE.match(m)}


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_what_the_package_imports(package: str) -> None:
    modules = _modules(ROOT / "src" / package / package)
    expected = ({ROSDEP_KEYS[m] for m in _third_party(modules)}
                | {m for m in modules if INTERFACE.match(m)}
                | {m for m in modules if m in PACKAGES and m != package})
    assert _declared(package) == expected


def test_requirements_pin_what_the_code_imports_and_dev_what_only_the_tests_do() -> None:
    runtime = {DISTRIBUTIONS[m] for p in PACKAGES for m in _third_party(
        _modules(ROOT / "src" / p / p))}
    tooling = {DISTRIBUTIONS[m] for folder in ("tests", "benchmarks")
               for m in _third_party(_modules(ROOT / folder))
               if m not in {"tests", *_benchmark_modules()}}
    assert runtime <= _pinned("requirements.txt")
    assert tooling - runtime <= _pinned("requirements-dev.txt")
    assert _pinned("requirements.txt").isdisjoint(_pinned("requirements-dev.txt"))


def _benchmark_modules() -> set[str]:
    """The benchmarks import each other as top-level modules."""
    return {path.stem for path in (ROOT / "benchmarks").glob("*.py")}
