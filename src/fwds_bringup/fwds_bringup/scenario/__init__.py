"""Scenario files: YAML describing robots, formation, controller, leader profile and timing,
validated on load (:mod:`~fwds_bringup.scenario.scenario`, field checks in
:mod:`~fwds_bringup.scenario.schema`), and the scenarios shipped with the package
(:mod:`~fwds_bringup.scenario.shipped`). Imports fwds_kinematics and fwds_sim.wire.contract.
"""
