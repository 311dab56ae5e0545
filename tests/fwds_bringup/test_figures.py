"""Figure 4 from a short run read back from its bag: four PNG panels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fwds_bringup.figures import estimated_wheelbase, write_figure4
from fwds_bringup.run_data import RunData, read_run
from fwds_bringup.sim_bag import write_sim_bag
from fwds_kinematics.batch import Formation, InitialState, LeaderSpec, Timing, simulate
from fwds_kinematics.controllers import LAWS, CascadeGains, ControllerName
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import Circle, Profile
from fwds_kinematics.state import ModelKind, Posture, RobotParams

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> RunData:
    """A leader on a circle with two FWDS followers (wheelbases 0.5 m and 0.4 m), 3 s."""
    law = ControllerSpec(ControllerName.CASCADE, CascadeGains(),
                         LAWS[ControllerName.CASCADE].default_reference)
    formation = Formation(
        LeaderSpec("leader", RobotParams(ModelKind.FWDS, 0.5), Profile((Circle(1.0, 10.0),))),
        (FollowerSpec("f1", RobotParams(ModelKind.FWDS, 0.5), Slot(1.9, np.deg2rad(-45.0)), law),
         FollowerSpec("f2", RobotParams(ModelKind.FWDS, 0.4), Slot(1.9, np.deg2rad(45.0)), law)))
    initial = InitialState(Posture.of(0.0, 0.0, 0.0, np.arcsin(0.05)), (
        Posture.of(-1.5, 0.5, np.deg2rad(-15.0), np.deg2rad(45.0)),
        Posture.of(-0.5, -0.5, np.deg2rad(-15.0), np.deg2rad(-45.0))))
    result = simulate(formation, initial, Timing(0.01, 3.0))
    bag = tmp_path_factory.mktemp("figures") / "bag"
    write_sim_bag(result, formation, "figures", "", bag)
    return read_run(bag)


def test_figure4_writes_four_non_empty_png_panels(run: RunData, tmp_path: Path) -> None:
    paths = write_figure4(run, tmp_path / "out")
    assert [p.name for p in paths] == ["fig4a_trajectories.png", "fig4b_velocities.png",
                                       "fig4c_position_error.png", "fig4d_heading_error.png"]
    for path in paths:
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE), path
        assert len(data) > 10_000, path  # a drawn panel, not an empty canvas


def test_the_footprints_use_each_cars_wheelbase_recovered_from_odometry(run: RunData) -> None:
    wheelbases = {name: estimated_wheelbase(robot) for name, robot in run.robots.items()}
    assert wheelbases == {"leader": pytest.approx(0.5), "f1": pytest.approx(0.5),
                          "f2": pytest.approx(0.4)}
