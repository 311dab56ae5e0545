"""The topic contract on the wire, without rclpy or any message package: names, keys and
message types (:mod:`~fwds_sim.wire.contract`), the QoS table, stamps, rejection reasons, the
encoders over a message kit, the decoders, the status records and the markers. Nodes use it
through :mod:`fwds_sim.ros.messages`; the bag layer through its rosbags kit.
"""
