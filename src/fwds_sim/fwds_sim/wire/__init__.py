"""The topic contract on the wire, without rclpy or any message package: names, keys and
message types (:mod:`~fwds_sim.wire.contract`), the QoS table, stamps, rejection reasons, the
encoders over a message kit, the decoders, the status records and the markers. Nodes use it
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
