"""A sweep's spec (sweep/spec.py): its cases are exactly those expected (grids, lists, seeded
uniform and Latin-hypercube samples, every controller, in order), and a bad spec exits 2
naming the field."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from fwds_bringup.cli import EXIT_BAD_INPUT, main
from fwds_bringup.sweep.spec import load_spec


def _spec(folder: Path, **fields: Any) -> Path:
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump({"scenario": "default", **fields}))
    return path


def test_grids_and_lists_make_every_combination_on_every_controller_last_fastest(
        tmp_path: Path) -> None:
    spec = load_spec(_spec(tmp_path, controllers=["front_point", "cascade"], axes={
        "robots.follower1.initial.x": {"grid": [-1.0, 1.0, 3]},
        "robots.follower2.initial.theta_deg": {"list": [0, 45]}}))
    cases = spec.cases()
    assert [c.index for c in cases] == list(range(12))
    assert [(dict(c.values)["robots.follower1.initial.x"],
             dict(c.values)["robots.follower2.initial.theta_deg"], c.controller)
            for c in cases[:4]] == [(-1.0, 0, "front_point"), (-1.0, 0, "cascade"),
                                    (-1.0, 45, "front_point"), (-1.0, 45, "cascade")]
    assert {dict(c.values)["robots.follower1.initial.x"] for c in cases} == {-1.0, 0.0, 1.0}


@pytest.mark.parametrize("method", ["uniform", "latin"])
def test_sampled_axes_are_drawn_together_within_bounds_the_same_for_a_seed(
        tmp_path: Path, method: str) -> None:
    fields = {"axes": {"robots.follower1.initial.x": {"uniform": [-2.0, 2.0]},
                       "controller.gains.k_y": {"uniform": [0.5, 4.0]}},
              "samples": {"count": 20, "method": method, "seed": 5}}
    cases = load_spec(_spec(tmp_path, **fields)).cases()
    again = load_spec(_spec(tmp_path, **fields)).cases()
    assert cases == again and len(cases) == 20
    xs = np.array([dict(c.values)["robots.follower1.initial.x"] for c in cases])
    assert np.all((xs >= -2.0) & (xs <= 2.0))
    if method == "latin":  # one sample in each twentieth of the range
        assert sorted(np.floor((xs + 2.0) / 4.0 * 20).astype(int)) == list(range(20))


@pytest.mark.parametrize(("axes", "extra", "field"), [
    ({"robots.nobody.initial.x": {"list": [1.0]}}, {}, "axes.robots.nobody.initial.x"),
    ({"robots.follower1.slot.distance": {"list": [1.0, -1.0]}}, {},
     "axes.robots.follower1.slot.distance"),
    ({"robots.follower1.initial.x": {"grid": [0.0, 1.0, 2.5]}}, {},
     "axes.robots.follower1.initial.x.grid"),
    ({"robots.follower1.initial.x": {"range": [0.0, 1.0]}}, {},
     "axes.robots.follower1.initial.x.(kind)"),
    ({}, {"controllers": ["front_point", "pid"]}, "controllers[1]"),
    ({}, {"workers": 3}, "workers"),
], ids=["no-such-robot", "refused-value", "fractional-count", "unknown-kind",
        "unknown-controller", "unknown-key"])
def test_a_bad_spec_exits_2_naming_the_field(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], axes: dict[str, Any],
        extra: dict[str, Any], field: str) -> None:
    spec = _spec(tmp_path, axes=axes, **extra)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{spec}: {field}:" in err, err
