"""Everything of ``fwds`` that starts DDS (with fwds_sim.ros, the only rclpy importer outside
the nodes): the confined environment, child processes, session helpers, the recorders, the
lockstep clock, the orchestrator of ``fwds run``, the replay player and ``fwds recontrol``.
Imports analysis, launch, bag, scenario, fwds_sim.wire and fwds_sim.ros.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.dds.errors import ChildExitedError, RunError, RunFailedError
    from fwds_bringup.dds.orchestrator import RunResult, Status, base_station, dry_run, run

_EXPORTS = {
    "RunResult": "fwds_bringup.dds.orchestrator",
    "Status": "fwds_bringup.dds.orchestrator",
    "base_station": "fwds_bringup.dds.orchestrator",
    "dry_run": "fwds_bringup.dds.orchestrator",
    "run": "fwds_bringup.dds.orchestrator",
    "ChildExitedError": "fwds_bringup.dds.errors",
    "RunError": "fwds_bringup.dds.errors",
    "RunFailedError": "fwds_bringup.dds.errors",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["ChildExitedError", "RunError", "RunFailedError", "RunResult", "Status", "base_station",
           "dry_run", "run"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
