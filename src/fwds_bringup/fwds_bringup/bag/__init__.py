"""The rosbag2 format without rclpy: errors (:class:`~fwds_bringup.bag.errors.BagError`),
keys (custom_data), format (typestore, rosbags message kit, offered QoS), MCAP scanning of bags
cut short, the whole-bag reader, the replay schedule, ``fwds info`` and the batch-bag writer.
Imports scenario, fwds_sim.wire and fwds_kinematics.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.bag.batch_writer import write_sim_bag
    from fwds_bringup.bag.errors import BagError
    from fwds_bringup.bag.reader import Bag, BagMessage, BagTopic, read_bag, read_custom_data
    from fwds_bringup.bag.schedule import ReplayOptions, plan_replay

_EXPORTS = {
    "Bag": "fwds_bringup.bag.reader",
    "BagMessage": "fwds_bringup.bag.reader",
    "BagTopic": "fwds_bringup.bag.reader",
    "read_bag": "fwds_bringup.bag.reader",
    "read_custom_data": "fwds_bringup.bag.reader",
    "BagError": "fwds_bringup.bag.errors",
    "write_sim_bag": "fwds_bringup.bag.batch_writer",
    "ReplayOptions": "fwds_bringup.bag.schedule",
    "plan_replay": "fwds_bringup.bag.schedule",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["Bag", "BagError", "BagMessage", "BagTopic", "ReplayOptions", "plan_replay", "read_bag",
           "read_custom_data", "write_sim_bag"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
