"""A run's node graph and parameters, pure: which nodes a scenario needs, who publishes and
subscribes what (:mod:`~fwds_bringup.launch.graph`), and each node's ROS params file
(:mod:`~fwds_bringup.launch.params`). Imports scenario, fwds_sim.wire and fwds_kinematics.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.launch.graph import NodeSpec, Topic, robot_names, topics
    from fwds_bringup.launch.hosts import Discovery, PacketFaults
    from fwds_bringup.launch.layout import Layout
    from fwds_bringup.launch.options import HostOptions, RunOptions, base_station_command
    from fwds_bringup.launch.params import node_specs, write_params

_EXPORTS = {
    "HostOptions": "fwds_bringup.launch.options",
    "RunOptions": "fwds_bringup.launch.options",
    "base_station_command": "fwds_bringup.launch.options",
    "NodeSpec": "fwds_bringup.launch.graph",
    "Topic": "fwds_bringup.launch.graph",
    "robot_names": "fwds_bringup.launch.graph",
    "topics": "fwds_bringup.launch.graph",
    "node_specs": "fwds_bringup.launch.params",
    "write_params": "fwds_bringup.launch.params",
    "Layout": "fwds_bringup.launch.layout",
    "Discovery": "fwds_bringup.launch.hosts",
    "PacketFaults": "fwds_bringup.launch.hosts",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["Discovery", "HostOptions", "Layout", "NodeSpec", "PacketFaults", "RunOptions", "Topic",
           "base_station_command", "node_specs", "robot_names", "topics", "write_params"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
