"""The rosbag2 format without rclpy: errors (:class:`~fwds_bringup.bag.errors.BagError`),
keys (custom_data), format (typestore, rosbags message kit, offered QoS), a bag's metadata read
one way, its raw messages streamed whatever shape it is in (whole, cut short, a bare MCAP file),
MCAP scanning of bags cut short, the whole-bag reader, the replay schedule, ``fwds info`` and
the batch-bag writer.
Imports scenario, fwds_sim.wire and fwds_kinematics.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_bringup.bag.batch_writer import write_sim_bag
    from fwds_bringup.bag.errors import BagError
    from fwds_bringup.bag.metadata import BagMetadata, read_metadata
    from fwds_bringup.bag.reader import Bag, BagMessage, BagTopic, read_bag, read_custom_data
    from fwds_bringup.bag.schedule import ReplayOptions, plan_replay
    from fwds_bringup.bag.stream import Streamed, stream_bag

_EXPORTS = {
    "Bag": "fwds_bringup.bag.reader",
    "BagMessage": "fwds_bringup.bag.reader",
    "BagTopic": "fwds_bringup.bag.reader",
    "read_bag": "fwds_bringup.bag.reader",
    "read_custom_data": "fwds_bringup.bag.reader",
    "BagError": "fwds_bringup.bag.errors",
    "BagMetadata": "fwds_bringup.bag.metadata",
    "read_metadata": "fwds_bringup.bag.metadata",
    "Streamed": "fwds_bringup.bag.stream",
    "stream_bag": "fwds_bringup.bag.stream",
    "write_sim_bag": "fwds_bringup.bag.batch_writer",
    "ReplayOptions": "fwds_bringup.bag.schedule",
    "plan_replay": "fwds_bringup.bag.schedule",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = ["Bag", "BagError", "BagMessage", "BagMetadata", "BagTopic", "ReplayOptions",
           "Streamed", "plan_replay", "read_bag", "read_custom_data", "read_metadata",
           "stream_bag", "write_sim_bag"]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
