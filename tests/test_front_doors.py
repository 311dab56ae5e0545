"""Each package's front door: ``__all__`` is what its ``__init__`` exports, each name loads from
the module its table names and is that module's object, the type checker's ``TYPE_CHECKING``
imports say the same names, and opening the door loads none of the modules behind it."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FRONT_DOORS = ("fwds_kinematics", "fwds_sim.wire", "fwds_bringup", "fwds_bringup.scenario",
               "fwds_bringup.bag", "fwds_bringup.analysis", "fwds_bringup.launch",
               "fwds_bringup.dds")


def _type_checking_names(package: str) -> set[str]:
    path = Path(importlib.import_module(package).__file__ or "")
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Name)
                and node.test.id == "TYPE_CHECKING"):
            names.update(alias.asname or alias.name for statement in node.body
                         if isinstance(statement, ast.ImportFrom) for alias in statement.names)
    return names


@pytest.mark.parametrize("package", FRONT_DOORS)
def test_every_exported_name_is_the_object_of_the_module_it_comes_from(package: str) -> None:
    front = importlib.import_module(package)
    table: dict[str, str] = front._EXPORTS
    assert sorted(front.__all__) == sorted(table) == sorted(_type_checking_names(package))
    for name, module in table.items():
        assert getattr(front, name) is getattr(importlib.import_module(module), name)
    assert set(front.__all__) <= set(dir(front))
    with pytest.raises(AttributeError, match="no_such_name"):
        _ = front.no_such_name


def test_opening_the_front_doors_loads_nothing_behind_them() -> None:
    code = ("import sys\n" + "".join(f"import {p}\n" for p in FRONT_DOORS)
            + "print(sorted(m for m in sys.modules if m.split('.')[0] in "
              "{'numpy', 'rclpy', 'matplotlib', 'rosbags', 'numba'}))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, timeout=60, cwd=ROOT)
    assert done.stdout.strip() == "[]"
