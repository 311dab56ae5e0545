"""fwds_bringup: the ``fwds`` orchestrator, scenarios, recording, replay and analysis."""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.analysis.metrics import compute_metrics
    from fwds_bringup.analysis.metrics_model import Metrics
    from fwds_bringup.analysis.run_data import read_run
    from fwds_bringup.analysis.series import RunData
    from fwds_bringup.launch.options import HostOptions, RunOptions
    from fwds_bringup.scenario.scenario import Scenario, load_scenario

_EXPORTS = {
    "Scenario": "fwds_bringup.scenario.scenario",
    "load_scenario": "fwds_bringup.scenario.scenario",
    "HostOptions": "fwds_bringup.launch.options",
    "RunOptions": "fwds_bringup.launch.options",
    "RunData": "fwds_bringup.analysis.series",
    "read_run": "fwds_bringup.analysis.run_data",
    "compute_metrics": "fwds_bringup.analysis.metrics",
    "Metrics": "fwds_bringup.analysis.metrics_model",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["HostOptions", "Metrics", "RunData", "RunOptions", "Scenario", "compute_metrics",
           "load_scenario", "read_run"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
