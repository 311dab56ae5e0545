"""Checks of the CDR writers and readers (:mod:`fwds_sim.wire.cdr` and the ``*_cdr`` modules):
on whole bags, and against rclpy's bytes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from fwds_sim.wire import cdr
from fwds_sim.wire.contract import CLOCK_TYPE, JOINT_STATE_TYPE, ODOMETRY_TYPE

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
FIXED = (ODOMETRY_TYPE, JOINT_STATE_TYPE, CLOCK_TYPE)


def fixed_layout_topics(bag: Path) -> dict[str, tuple[str, list[bytes]]]:
    """Each fixed-layout topic's type and payloads, in the bag's order."""
    topics: dict[str, tuple[str, list[bytes]]] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            if connection.msgtype in FIXED:
                topics.setdefault(connection.topic, (connection.msgtype, []))[1].append(
                    bytes(raw))
    return topics


def layout_of(msgtype: str, first: Any) -> cdr.Layout:
    if msgtype == ODOMETRY_TYPE:
        return cdr.odometry_layout(first.header.frame_id, first.child_frame_id)
    if msgtype == JOINT_STATE_TYPE:
        return cdr.joint_state_layout(first.header.frame_id, list(first.name),
                                      len(first.position), len(first.velocity),
                                      len(first.effort))
    return cdr.clock_layout()


def _flat(message: Any) -> list[float]:
    """Every number of a rosbags clock, odometry or joint state, in CDR order."""
    if hasattr(message, "clock"):
        return [message.clock.sec, message.clock.nanosec]
    head = [message.header.stamp.sec, message.header.stamp.nanosec]
    if hasattr(message, "name"):
        return [*head, *message.position, *message.velocity, *message.effort]
    pose, twist = message.pose, message.twist
    p, q = pose.pose.position, pose.pose.orientation
    v, w = twist.twist.linear, twist.twist.angular
    return [*head, p.x, p.y, p.z, q.x, q.y, q.z, q.w, *pose.covariance, v.x, v.y, v.z,
            w.x, w.y, w.z, *twist.covariance]


def assert_decodes_as_rosbags(bag: Path) -> None:
    """Every message on the bag's clock, odometry and joint-state topics matches the layout of
    its topic's first message and decodes, a topic at a time, to the numbers rosbags decodes
    one message at a time."""
    topics = fixed_layout_topics(bag)
    assert len(topics) >= 1 + 3 * 3 + 1  # clock, three topics per robot, leader posture
    for topic, (msgtype, payloads) in topics.items():
        layout = layout_of(msgtype, TYPESTORE.deserialize_cdr(payloads[0], msgtype))
        recs, matched = cdr.unpack(layout, payloads)
        assert matched.all(), topic
        names = layout.dtype.names or ()
        decoded = np.column_stack([np.asarray(recs[n], dtype=np.float64).reshape(len(recs), -1)
                                   for n in names])
        expected = np.array([_flat(TYPESTORE.deserialize_cdr(raw, msgtype))
                             for raw in payloads], dtype=np.float64)
        np.testing.assert_array_equal(decoded, expected, err_msg=topic)


def assert_rclpy_bytes_but_for_padding(theirs: bytes, ours: bytes, widest: int) -> None:
    """``theirs`` (rclpy's serialization, which leaves alignment padding uninitialised) equals
    ``ours`` (padding zero) but where a byte of ours is padding: zero from there up to the next
    offset aligned to 4 or 8 (no wider than ``widest``, the widest primitive, in bytes) counted
    from the end of the 4-byte encapsulation header, and fewer than that many bytes before it."""
    assert len(theirs) == len(ours)
    widths = [w for w in (4, 8) if w <= widest]
    for i in (i for i, (a, b) in enumerate(zip(theirs, ours, strict=True)) if a != b):
        ends = [(w, i + 1 + (-(i + 1 - 4) % w)) for w in widths]
        assert any(end - i < w and not any(ours[i:end]) for w, end in ends), (
            f"byte {i}: {theirs[i]} against {ours[i]}, not alignment padding")
