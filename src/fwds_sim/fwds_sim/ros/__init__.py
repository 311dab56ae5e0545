"""Node plumbing over rclpy: the wire's encoders bound to rclpy messages
(:mod:`~fwds_sim.ros.messages`), QoS profiles, declared parameters, the start gate, input
pairing and rejections, and a node process's ``main``.
"""
