"""A run's node graph and parameters, pure: which nodes a scenario needs, who publishes and
subscribes what (:mod:`~fwds_bringup.launch.graph`), and each node's ROS params file
(:mod:`~fwds_bringup.launch.params`). Imports scenario, fwds_sim.wire and fwds_kinematics.
"""
