"""The topic contract on the wire, without rclpy or any message package: names, keys and
message types (:mod:`~fwds_sim.wire.contract`), the QoS table, stamps, rejection reasons, and
one module per message (its layout, build over a message kit, bytes, reading and whole-topic
packing): :mod:`~fwds_sim.wire.odometry`, :mod:`~fwds_sim.wire.joint_states`,
:mod:`~fwds_sim.wire.cmd_drive`, :mod:`~fwds_sim.wire.leader_posture`,
:mod:`~fwds_sim.wire.clock`, :mod:`~fwds_sim.wire.controller_state`,
:mod:`~fwds_sim.wire.status` (``/diagnostics``) and :mod:`~fwds_sim.wire.markers`. Nodes use it
through :mod:`fwds_sim.ros.messages`; the bag layer through its rosbags kit.
"""

from typing import TYPE_CHECKING

from fwds_kinematics.exports import lazy

if TYPE_CHECKING:
    from fwds_sim.wire.contract import (
        CLOCK_TOPIC,
        DIAGNOSTICS_TOPIC,
        LEADER_POSTURE_TOPIC,
        MARKERS_TOPIC,
        Mode,
        RunMode,
        cmd_drive_topic,
        joint_states_topic,
        odom_topic,
    )
    from fwds_sim.wire.errors import BadMessageError, RejectReason
    from fwds_sim.wire.qos import QOS, QosKind, QosSpec, RealtimeQos
    from fwds_sim.wire.status import CarStatus, ControllerStatus, StatusFields

_EXPORTS = {
    "CLOCK_TOPIC": "fwds_sim.wire.contract",
    "DIAGNOSTICS_TOPIC": "fwds_sim.wire.contract",
    "LEADER_POSTURE_TOPIC": "fwds_sim.wire.contract",
    "MARKERS_TOPIC": "fwds_sim.wire.contract",
    "Mode": "fwds_sim.wire.contract",
    "RunMode": "fwds_sim.wire.contract",
    "cmd_drive_topic": "fwds_sim.wire.contract",
    "joint_states_topic": "fwds_sim.wire.contract",
    "odom_topic": "fwds_sim.wire.contract",
    "QOS": "fwds_sim.wire.qos",
    "QosKind": "fwds_sim.wire.qos",
    "QosSpec": "fwds_sim.wire.qos",
    "RealtimeQos": "fwds_sim.wire.qos",
    "BadMessageError": "fwds_sim.wire.errors",
    "RejectReason": "fwds_sim.wire.errors",
    "CarStatus": "fwds_sim.wire.status",
    "ControllerStatus": "fwds_sim.wire.status",
    "StatusFields": "fwds_sim.wire.status",
}
"""Each public name and the module that defines it, loaded on first use."""

__all__ = [
    "CLOCK_TOPIC",
    "DIAGNOSTICS_TOPIC",
    "LEADER_POSTURE_TOPIC",
    "MARKERS_TOPIC",
    "QOS",
    "BadMessageError",
    "CarStatus",
    "ControllerStatus",
    "Mode",
    "QosKind",
    "QosSpec",
    "RealtimeQos",
    "RejectReason",
    "RunMode",
    "StatusFields",
    "cmd_drive_topic",
    "joint_states_topic",
    "odom_topic",
]

__getattr__, __dir__ = lazy(__name__, _EXPORTS)
