"""The run-data reader's vectorised CDR path: on shipped scenarios' bags it decodes what
rosbags decodes, message by message, and a message of another layout goes the per-message way
and still reads back right."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.analysis.series import RunData
from fwds_sim.wire import cdr
from fwds_sim.wire.contract import (
    HEADER_TYPE,
    START_TOPIC,
    joint_states_topic,
    odom_topic,
)
from tests.support.bringup_support import assert_same_tree, run_sim
from tests.support.cdr_support import assert_decodes_as_rosbags, fixed_layout_topics, layout_of

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.fixture(scope="module", params=["default", "jamming_comparison"])
def bag(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sim(tmp_path_factory.mktemp(request.param), request.param, 0.5) / "bag"


def test_every_fixed_layout_message_decodes_as_rosbags_decodes_it(bag: Path) -> None:
    assert_decodes_as_rosbags(bag)


def _per_message(bag: Path, monkeypatch: pytest.MonkeyPatch) -> RunData:
    """``read_run`` with no payload matching its layout: every message through rosbags."""
    def nothing_matches(layout: cdr.Layout, payloads: list[bytes]) -> Any:
        return cdr.records(layout, 0), np.zeros(len(payloads), dtype=np.bool_)

    with monkeypatch.context() as patch:
        patch.setattr(cdr, "unpack", nothing_matches)
        return read_run(bag)


def _rewritten(bag: Path, dest: Path, change: dict[tuple[str, int], Any],
               start_ns: int | None = None) -> Path:
    """A copy of ``bag`` with message ``i`` of ``topic`` replaced by ``change[topic, i]`` (a
    rosbags message) and, if ``start_ns`` is given, a ``/fwds/start`` stamped then."""
    with Reader(bag) as reader, Writer(dest, version=9,
                                        storage_plugin=StoragePlugin.MCAP) as writer:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        for key, value in info["custom_data"].items():
            writer.set_custom_data(key, value)
        out = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=TYPESTORE)
               for c in reader.connections}
        if start_ns is not None:
            start = writer.add_connection(START_TOPIC, HEADER_TYPE, typestore=TYPESTORE)
            header = TYPESTORE.types[HEADER_TYPE](
                stamp=TYPESTORE.types["builtin_interfaces/msg/Time"](
                    sec=start_ns // 10**9, nanosec=start_ns % 10**9), frame_id="")
            writer.write(start, 0, TYPESTORE.serialize_cdr(header, HEADER_TYPE))
        seen: dict[str, int] = {}
        for connection, timestamp, raw in reader.messages():
            index = seen[connection.topic] = seen.get(connection.topic, -1) + 1
            message = change.get((connection.topic, index))
            data = raw if message is None else TYPESTORE.serialize_cdr(message,
                                                                       connection.msgtype)
            writer.write(out[connection.id], timestamp, data)
    return dest


def test_reading_a_topic_at_a_time_equals_reading_message_by_message(
        bag: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A start stamp makes it read the command delays too (as for a realtime recording).
    started = _rewritten(bag, tmp_path / "started", {}, start_ns=-1_000_000)
    vectorised = read_run(started)
    assert vectorised.command_delays_ns is not None and len(vectorised.command_delays_ns)
    assert_same_tree(vectorised, _per_message(started, monkeypatch))


def _message(bag: Path, topic: str, index: int) -> Any:
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.topic == topic]
        for i, (connection, _, raw) in enumerate(reader.messages(connections=wanted)):
            if i == index:
                return TYPESTORE.deserialize_cdr(raw, connection.msgtype)
    raise AssertionError(f"no message {index} on {topic}")


def test_messages_of_another_layout_read_back_through_the_per_message_path(
        bag: Path, tmp_path: Path) -> None:
    run = read_run(bag)
    follower = next(name for name in run.robots if name != run.leader)
    odom = _message(bag, odom_topic(follower), 5)
    moved = dataclasses.replace(odom.pose.pose.position, x=odom.pose.pose.position.x + 1.0)
    other_frame = dataclasses.replace(
        odom, header=dataclasses.replace(odom.header, frame_id="map"),
        pose=dataclasses.replace(odom.pose, pose=dataclasses.replace(odom.pose.pose,
                                                                     position=moved)))
    joints = _message(bag, joint_states_topic(run.leader), 7)
    # The same joints in the other order, and one more: the values read must not change.
    other_joints = dataclasses.replace(
        joints, name=[*reversed(joints.name), "extra"],
        position=np.array([*joints.position[::-1], 9.0]),
        velocity=np.array([*joints.velocity[::-1], 9.0]))
    changed = _rewritten(bag, tmp_path / "changed", {(odom_topic(follower), 5): other_frame,
                                                     (joint_states_topic(run.leader), 7):
                                                     other_joints})
    payloads = fixed_layout_topics(changed)
    for topic, index in ((odom_topic(follower), 5), (joint_states_topic(run.leader), 7)):
        msgtype, raws = payloads[topic]
        _, matched = cdr.unpack(layout_of(msgtype, TYPESTORE.deserialize_cdr(raws[0], msgtype)),
                                raws)
        assert np.flatnonzero(~matched).tolist() == [index], topic
    back = read_run(changed)
    expected_x = run.robots[follower].x.copy()
    expected_x[5] += 1.0
    np.testing.assert_array_equal(back.robots[follower].x, expected_x)
    assert_same_tree(dataclasses.replace(back.robots[follower], x=run.robots[follower].x),
                 run.robots[follower])
    assert_same_tree(back.robots[run.leader], run.robots[run.leader])
