"""How the wire layer builds messages without importing a message library.

Each message's module (:mod:`fwds_sim.wire.odometry`, ...) builds it through a :class:`MessageKit`:
``make("pkg/msg/Type", field=value, ...)`` returns that message with the given fields and the
type's defaults elsewhere. Values are plain Python (floats, ints, strings, lists, nested
messages made by the same kit); the kit turns them into what its library stores (rclpy's
``bytes`` for a ``byte`` field, rosbags' numpy arrays for numeric sequences). Two kits exist:
rclpy's for the nodes (:mod:`fwds_sim.ros.messages`) and rosbags' for the batch bag writer
(:mod:`fwds_bringup.bag.format`), so both write the same messages from one code path.
"""

from __future__ import annotations

from typing import Any, Protocol

from fwds_sim.wire.time import stamp_parts


class MessageKit(Protocol):
    """Builds messages of one message library by ROS type name."""

    def make(self, msgtype: str, /, **fields: Any) -> Any:
        """A ``msgtype`` message with ``fields`` set and the type's defaults elsewhere."""
        ...


def stamp_message(kit: MessageKit, stamp_ns: int) -> Any:
    """``builtin_interfaces/Time`` of integer nanoseconds."""
    sec, nanosec = stamp_parts(stamp_ns)
    return kit.make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)


def header_message(kit: MessageKit, stamp_ns: int, frame_id: str = "") -> Any:
    """``std_msgs/Header``."""
    return kit.make("std_msgs/msg/Header", stamp=stamp_message(kit, stamp_ns),
                    frame_id=frame_id)
