"""Shared set-up of the bringup tests (imported as ``tests.support.bringup_support``)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

from fwds_bringup.cli import EXIT_OK, main
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import Formation, LeaderSpec
from fwds_kinematics.controllers import LAWS, CascadeGains, ControllerName
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import Circle, Profile
from fwds_kinematics.state import ModelKind, RobotParams


def mixed_formation() -> Formation:
    """A leader on a circle, an FWDS follower ``f1`` and a conventional one ``f2`` with another
    wheelbase and wheel radius, so bags exercise both models and both drive joints."""
    fwds = RobotParams(ModelKind.FWDS, 0.5)
    conventional = RobotParams(ModelKind.CONVENTIONAL, 0.4, wheel_radius=0.08)
    law = ControllerSpec(ControllerName.CASCADE, CascadeGains(),
                         LAWS[ControllerName.CASCADE].default_reference)
    return Formation(
        LeaderSpec("leader", fwds, Profile((Circle(1.0, 10.0),))),
        (FollowerSpec("f1", fwds, Slot(1.9, np.deg2rad(-45.0)), law),
         FollowerSpec("f2", conventional, Slot(1.9, np.deg2rad(45.0)), law)),
    )


def short_scenario(folder: Path, name: str, duration: float, **changes: object) -> Path:
    """The shipped scenario ``name`` cut to ``duration`` (s), top-level keys replaced by
    ``changes``, written to ``folder``; returns the file's path."""
    document = yaml.safe_load(resolve(name).read_text())
    document["timing"]["duration"] = duration
    document.update(changes)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def run_sim(folder: Path, name: str, duration: float, *, figures: bool = False,
            **changes: object) -> Path:
    """``fwds sim`` of :func:`short_scenario` (``name``, ``duration``, ``changes``) into
    ``folder / "run"``, which it returns (bag/, metrics.json and, if ``figures``, the
    figures: most tests read only the bag, and drawing costs about a second)."""
    scenario = short_scenario(folder, name, duration, **changes)
    quiet = [] if figures else ["--no-figures"]
    assert main(["sim", str(scenario), "--out", str(folder / "run"), *quiet]) == EXIT_OK
    return folder / "run"


def diverging_scenario(folder: Path) -> Path:
    """straight_line for 3 s with a divergence distance of 1 m, written to ``folder``: the
    paper's printed law diverges on it."""
    scenario = short_scenario(folder, "straight_line", 3.0)
    document = yaml.safe_load(scenario.read_text())
    document["timing"]["divergence_distance"] = 1.0
    scenario.write_text(yaml.safe_dump(document))
    return scenario


def _number(text: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise AssertionError(f"{where}: {text!r} differs and is not a number") from None


def assert_same_tree(a: object, b: object, where: str = "run", *,
                     tolerance: float = 0.0) -> None:
    """Equality of two trees of dataclasses, dicts, sequences and arrays (arrays of one dtype,
    NaN equal to NaN): exact (bit for bit), or floats, and strings that are numbers, within
    ``tolerance`` (absolute); ``where`` names the first difference."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(b) is type(a), where
        for field in dataclasses.fields(a):
            assert_same_tree(getattr(a, field.name), getattr(b, field.name),
                             f"{where}.{field.name}", tolerance=tolerance)
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), where
        for key in a:
            assert_same_tree(a[key], b[key], f"{where}[{key!r}]", tolerance=tolerance)
    elif isinstance(a, tuple | list):
        assert type(b) is type(a) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same_tree(x, y, f"{where}[{i}]", tolerance=tolerance)
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype, where
        if tolerance and a.dtype.kind == "f":
            np.testing.assert_allclose(b, a, rtol=0.0, atol=tolerance, err_msg=where,
                                       strict=True)
        else:
            np.testing.assert_array_equal(a, b, err_msg=where, strict=True)
    elif isinstance(a, float) and isinstance(b, float) and tolerance:
        assert a == b or abs(a - b) <= tolerance or (math.isnan(a) and math.isnan(b)), (
            f"{where}: {a!r} against {b!r}")
    elif isinstance(a, str) and isinstance(b, str) and tolerance and a != b:
        # Numbers written as text (a /diagnostics value) compare as the numbers they are.
        assert_same_tree(_number(a, where), _number(b, where), where, tolerance=tolerance)
    else:
        assert a == b, where
