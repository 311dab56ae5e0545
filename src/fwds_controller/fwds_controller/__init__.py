"""ROS 2 node: one follower formation controller per node."""
