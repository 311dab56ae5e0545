"""Analysis of recorded runs, pure (never rclpy): a bag read into typed time series
(:mod:`~fwds_bringup.analysis.run_data`), the metrics of metrics.json
(:mod:`~fwds_bringup.analysis.metrics`, schema in :mod:`~fwds_bringup.analysis.metrics_model`),
the figures, the report pages, and the pipeline that writes them for ``fwds sim``, ``fwds run``
and ``fwds report`` (:mod:`~fwds_bringup.analysis.pipeline`). Imports bag, launch, scenario,
fwds_sim.wire and fwds_kinematics.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.analysis.metrics import compute_metrics, write_metrics
    from fwds_bringup.analysis.metrics_model import FollowerMetrics, Metrics, read_metrics
    from fwds_bringup.analysis.pipeline import ReportSummary, RunSummary, analyse, report, write_all
    from fwds_bringup.analysis.run_data import BatchTap, read_run
    from fwds_bringup.analysis.series import ControllerSeries, LinkSeries, RobotSeries, RunData

_EXPORTS = {
    "ControllerSeries": "fwds_bringup.analysis.series",
    "LinkSeries": "fwds_bringup.analysis.series",
    "RobotSeries": "fwds_bringup.analysis.series",
    "RunData": "fwds_bringup.analysis.series",
    "BatchTap": "fwds_bringup.analysis.run_data",
    "read_run": "fwds_bringup.analysis.run_data",
    "compute_metrics": "fwds_bringup.analysis.metrics",
    "write_metrics": "fwds_bringup.analysis.metrics",
    "FollowerMetrics": "fwds_bringup.analysis.metrics_model",
    "Metrics": "fwds_bringup.analysis.metrics_model",
    "read_metrics": "fwds_bringup.analysis.metrics_model",
    "ReportSummary": "fwds_bringup.analysis.pipeline",
    "RunSummary": "fwds_bringup.analysis.pipeline",
    "analyse": "fwds_bringup.analysis.pipeline",
    "report": "fwds_bringup.analysis.pipeline",
    "write_all": "fwds_bringup.analysis.pipeline",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["BatchTap", "ControllerSeries", "FollowerMetrics", "LinkSeries", "Metrics",
           "ReportSummary", "RobotSeries", "RunData", "RunSummary", "analyse", "compute_metrics",
           "read_metrics", "read_run", "report", "write_all", "write_metrics"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
