"""Scenario files: YAML describing robots, formation, controller, leader profile and timing,
validated on load (:mod:`~fwds_bringup.scenario.scenario`, field checks in
:mod:`~fwds_bringup.scenario.schema`), and the scenarios shipped with the package
(:mod:`~fwds_bringup.scenario.shipped`). Imports fwds_kinematics and fwds_sim.wire.contract.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.scenario.scenario import (
        Scenario,
        default_controller,
        load_scenario,
        parse_scenario,
    )
    from fwds_bringup.scenario.shipped import resolve, shipped_names

_EXPORTS = {
    "Scenario": "fwds_bringup.scenario.scenario",
    "default_controller": "fwds_bringup.scenario.scenario",
    "load_scenario": "fwds_bringup.scenario.scenario",
    "parse_scenario": "fwds_bringup.scenario.scenario",
    "resolve": "fwds_bringup.scenario.shipped",
    "shipped_names": "fwds_bringup.scenario.shipped",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["Scenario", "default_controller", "load_scenario", "parse_scenario", "resolve",
           "shipped_names"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
