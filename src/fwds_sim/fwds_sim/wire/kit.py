"""How the wire layer builds messages without importing a message library.

The encoders (:mod:`fwds_sim.wire.encode`) build every message through a :class:`MessageKit`:
``make("pkg/msg/Type", field=value, ...)`` returns that message with the given fields and the
type's defaults elsewhere. Values are plain Python (floats, ints, strings, lists, nested
messages made by the same kit); the kit turns them into what its library stores (rclpy's
``bytes`` for a ``byte`` field, rosbags' numpy arrays for numeric sequences). Two kits exist:
rclpy's for the nodes (:mod:`fwds_sim.ros.messages`) and rosbags' for the batch bag writer
(:mod:`fwds_bringup.bag.format`), so both write the same messages from one code path.
"""

from __future__ import annotations

from typing import Any, Protocol


class MessageKit(Protocol):
    """Builds messages of one message library by ROS type name."""

    def make(self, msgtype: str, /, **fields: Any) -> Any:
        """A ``msgtype`` message with ``fields`` set and the type's defaults elsewhere."""
        ...
