"""A publisher as rclpy's graph introspection lists it, for the tests that write the graph a
node sees (``get_publishers_info_by_topic``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Endpoint:
    """The fields of ``rclpy.topic_endpoint_info.TopicEndpointInfo`` the project reads."""

    node_name: str
    node_namespace: str
    endpoint_gid: list[int]
