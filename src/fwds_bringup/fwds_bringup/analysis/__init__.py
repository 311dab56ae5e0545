"""Analysis of recorded runs, pure (never rclpy): a bag read into typed time series
(:mod:`~fwds_bringup.analysis.run_data`), the metrics of metrics.json
(:mod:`~fwds_bringup.analysis.metrics`, schema in :mod:`~fwds_bringup.analysis.metrics_model`),
the figures, the report pages, and the pipeline that writes them for ``fwds sim``, ``fwds run``
and ``fwds report`` (:mod:`~fwds_bringup.analysis.pipeline`). Imports bag, launch, scenario,
fwds_sim.wire and fwds_kinematics.
"""
