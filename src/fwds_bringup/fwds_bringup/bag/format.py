"""The rosbag2 format as this project writes and reads it, without rclpy: the ``custom_data``
keys, the typestore, and the QoS offered on each topic as rosbag2 metadata records it.
"""

from __future__ import annotations

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.typesys import Stores, get_typestore

SCENARIO_KEY = "fwds.scenario"
"""``custom_data`` key of the scenario's YAML text."""


SCENARIO_NAME_KEY = "fwds.scenario_name"
"""``custom_data`` key of the scenario's name."""


_UNSPECIFIED = QosTime(sec=0, nsec=0)  # rmw's "unspecified": the default (infinite) duration


DATA_QOS = Qos(QosHistory.KEEP_LAST, 100, QosReliability.RELIABLE, QosDurability.VOLATILE,
               _UNSPECIFIED, _UNSPECIFIED, QosLiveliness.AUTOMATIC, _UNSPECIFIED, False)
"""Offered QoS of the data topics, as the nodes offer them: reliable, volatile, keep last 100."""


CLOCK_QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
                _UNSPECIFIED, _UNSPECIFIED, QosLiveliness.AUTOMATIC, _UNSPECIFIED, False)
"""Offered QoS of ``/clock``, as the recorder offers it: reliable, keep last 10."""


# For the connections' message definitions and _cdr's check; the messages are rclpy's.
_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
