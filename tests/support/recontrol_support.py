"""The scenario and the ``fwds sim`` run the recontrol tests share (imported as
``tests.support.recontrol_support``)."""

from __future__ import annotations

from pathlib import Path

import yaml

from fwds_bringup.cli import main
from tests.support.bringup_support import short_scenario

STEPS = 201
"""Steps 0 .. 200 of the 2 s scenario at dt = 0.01 s."""
REPRODUCED = 1e-9
"""Largest |new - recorded| (rad/s) allowed with the recorded controller."""
DRIVE_JOINT = {"follower1": "front_wheel", "follower2": "rear_wheel"}
"""Each follower's drive joint in the recontrol scenario."""


def recontrol_scenario(folder: Path, duration: float) -> Path:
    """The default scenario, ``duration`` s, the law every second step: follower1 on the
    cascade law, follower2 a conventional car on front_point."""
    path = short_scenario(folder, "default", duration)
    document = yaml.safe_load(path.read_text())
    document["timing"]["control_every"] = 2
    document["robots"]["follower1"]["controller"] = {"name": "cascade"}
    document["robots"]["follower2"].update(model="conventional", wheel_radius=0.08)
    path.write_text(yaml.safe_dump(document))
    return path


def sim_run(folder: Path) -> Path:
    """A 2 s ``fwds sim`` run of :func:`recontrol_scenario` in ``folder``: its directory."""
    assert main(["sim", str(recontrol_scenario(folder, 2.0)), "--out", str(folder / "run"),
                 "--no-figures"]) == 0
    return folder / "run"
