"""The rosbag2 format without rclpy: errors (:class:`~fwds_bringup.bag.errors.BagError`),
keys (custom_data), format (typestore, rosbags message kit, offered QoS), MCAP scanning of bags
cut short, the whole-bag reader, the replay schedule, ``fwds info`` and the batch-bag writer.
Imports scenario, fwds_sim.wire and fwds_kinematics.
"""
