"""The regions study (benchmarks/regions_study.py, ``make regions``): the checked-in
docs/regions.md is what its checked-in Parquet files make, each file holds exactly its spec's
cases, and a row of each study is what the engine gives for that case today (so a change to
a law that moves the page fails here until ``make regions`` is run)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

from fwds_bringup.sweep.runner import run_case
from fwds_bringup.sweep.spec import load_spec
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE

ROOT = Path(__file__).resolve().parents[2]
FOLDER = ROOT / "docs" / "regions"


@pytest.fixture(scope="module")
def study() -> ModuleType:
    spec = importlib.util.spec_from_file_location("regions_study",
                                                  ROOT / "benchmarks" / "regions_study.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def studies(study: ModuleType) -> dict[str, list[dict[str, Any]]]:
    loaded: dict[str, list[dict[str, Any]]] = study.load(FOLDER)
    return loaded


def test_the_checked_in_page_is_what_its_parquet_files_make(
        study: ModuleType, studies: dict[str, list[dict[str, Any]]]) -> None:
    assert study.page(studies) == (ROOT / "docs" / "regions.md").read_text(encoding="utf-8")


def test_every_spec_of_the_folder_is_a_study_of_the_page(study: ModuleType) -> None:
    assert sorted(p.stem for p in FOLDER.glob("*.yaml")) == sorted(study.STUDIES)


def test_each_parquet_holds_exactly_the_cases_of_its_spec(
        study: ModuleType, studies: dict[str, list[dict[str, Any]]]) -> None:
    for name in study.STUDIES:
        spec = load_spec(FOLDER / f"{name}.yaml")
        held = [(r["case"], r["controller"], *(r[path] for path in spec.paths))
                for r in studies[name]]
        wanted = [(c.index, c.controller, *(v for _, v in c.values)) for c in spec.cases()]
        assert held == wanted, name
        assert all(r["error"] is None for r in studies[name]), name


def _same(stored: Any, now: Any) -> bool:
    if isinstance(stored, float) and isinstance(now, float):
        # Another CPU's vector sine may round an ulp apart, and an unstable loop grows it.
        return math.isclose(stored, now, rel_tol=1e-6, abs_tol=1e-9)
    return bool(stored == now)


def test_a_row_of_each_study_is_what_the_engine_gives_for_its_case_today(
        study: ModuleType, studies: dict[str, list[dict[str, Any]]]) -> None:
    for name in study.STUDIES:
        spec = load_spec(FOLDER / f"{name}.yaml")
        # The middle of the study (a link impaired, in the link studies), on a law that
        # converges: the printed law's blow-up would grow an ulp past any tolerance.
        stable = [c for c in spec.cases() if c.controller != "paper"]
        case = stable[len(stable) // 2] if stable else spec.cases()[0]
        now = run_case(spec, case, DEFAULT_ENGINE)
        stored = studies[name][case.index]
        # Of the printed law alone, what it did and not its blown-up numbers.
        keys = list(stored) if stable else ["converged", "blown_up", "diverged"]
        different = {key: (stored[key], now[key]) for key in keys
                     if not _same(stored[key], now[key])}
        assert not different, (name, case.index, different)
