"""ROS 2 nodes: one simulated car per node, and the leader driver."""
