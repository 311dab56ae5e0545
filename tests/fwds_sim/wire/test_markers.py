"""What a robot's markers show (body, front wheel, a bounded trail and a follower's target), and
their bytes: those rosbags and rclpy serialize the message to."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import pytest
from rclpy.serialization import serialize_message

from fwds_bringup.bag.format import ROSBAGS_KIT, TYPESTORE, serialize
from fwds_kinematics.obstacles import CircleObstacle, PolygonObstacle
from fwds_kinematics.state import Posture
from fwds_sim.ros.messages import RclpyKit
from fwds_sim.wire.contract import MARKER_ARRAY_TYPE, WORLD_FRAME
from fwds_sim.wire.markers import (
    ARROW,
    BODY_ID,
    CIRCLE_SIDES,
    LINE_STRIP,
    OBSTACLES_NS,
    SPHERE,
    TARGET_ID,
    TRAIL_ID,
    TRAIL_LENGTH,
    WHEEL_ID,
    Artist,
    Shape,
    marker_array_cdr,
    obstacle_shapes,
    robot_colours,
)
from tests.support.cdr_support import assert_rclpy_bytes_but_for_padding


def test_markers_draw_body_wheel_trail_and_target_and_the_trail_is_bounded() -> None:
    artist = Artist("f1", 0.5, (0.1, 0.2, 0.3))
    for k in range(TRAIL_LENGTH + 5):
        shapes = artist.shapes(Posture.of(0.01 * k, 0.0, 0.0, 0.3), (1.0, 2.0))
    assert {s.marker_id: s.kind for s in shapes} == {
        BODY_ID: LINE_STRIP, WHEEL_ID: ARROW, TRAIL_ID: LINE_STRIP, TARGET_ID: SPHERE}
    assert {s.robot for s in shapes} == {"f1"}
    by_id = {s.marker_id: s for s in shapes}
    trail = by_id[TRAIL_ID].points
    assert len(trail) == TRAIL_LENGTH
    assert trail[-1] == (0.01 * (TRAIL_LENGTH + 4), 0.0)  # the newest last, the oldest gone
    assert by_id[WHEEL_ID].yaw == pytest.approx(0.3)
    assert (by_id[TARGET_ID].x, by_id[TARGET_ID].y) == (1.0, 2.0)


def test_the_body_outline_spans_the_rear_axle_to_the_front_point_with_a_margin() -> None:
    (body, *_) = Artist("r", 2.0, (1.0, 0.0, 0.0)).shapes(Posture.of(0.0, 0.0, 0.0, 0.0), None)
    xs, ys = zip(*body.points, strict=True)
    assert (min(xs), max(xs)) == (pytest.approx(-2.1), pytest.approx(0.1))
    assert (min(ys), max(ys)) == (pytest.approx(-0.4), pytest.approx(0.4))
    assert body.points[0] == body.points[-1]  # a closed line strip


def test_each_obstacle_is_a_closed_outline_in_the_world_frame() -> None:
    circle, square = obstacle_shapes([CircleObstacle(1.0, 2.0, 0.5), PolygonObstacle(
        ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)))])
    assert (circle.robot, circle.marker_id, circle.kind) == (OBSTACLES_NS, 0, LINE_STRIP)
    assert len(circle.points) == CIRCLE_SIDES + 1 and circle.points[0] == circle.points[-1]
    assert all(math.hypot(x - 1.0, y - 2.0) == pytest.approx(0.5) for x, y in circle.points)
    assert square.marker_id == 1 and square.points == (
        (0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0))


def test_the_leader_has_its_colour_and_the_palette_repeats_for_many_followers() -> None:
    colours = robot_colours(8)
    assert len(colours) == 9
    assert colours[0] not in colours[1:]
    assert colours[1] == colours[7]


Make = Callable[..., Any]


def _message(make: Make, stamp_ns: int, shapes: Sequence[Shape]) -> Any:
    """The MarkerArray of ``shapes`` built field by field as a message: the reference."""
    sec, nanosec = divmod(stamp_ns, 10**9)
    header = make("std_msgs/msg/Header", frame_id=WORLD_FRAME,
                  stamp=make("builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec))
    return make(MARKER_ARRAY_TYPE, markers=[make(
        "visualization_msgs/msg/Marker", header=header, ns=s.robot, id=s.marker_id,
        type=s.kind, action=0,
        pose=make("geometry_msgs/msg/Pose",
                  position=make("geometry_msgs/msg/Point", x=s.x, y=s.y),
                  orientation=make("geometry_msgs/msg/Quaternion", z=math.sin(0.5 * s.yaw),
                                   w=math.cos(0.5 * s.yaw))),
        scale=make("geometry_msgs/msg/Vector3", x=s.scale[0], y=s.scale[1], z=s.scale[2]),
        color=make("std_msgs/msg/ColorRGBA", r=s.rgba[0], g=s.rgba[1], b=s.rgba[2],
                   a=s.rgba[3]),
        points=[make("geometry_msgs/msg/Point", x=x, y=y) for x, y in s.points])
        for s in shapes])


def _formation(steps: int) -> list[Shape]:
    """The leader's and a follower's markers after ``steps`` marker periods."""
    leader, follower = Artist("leader", 0.5, (0.9, 0.2, 0.2)), Artist("f1", 0.4, (0.1, 0.4, 0.8))
    for k in range(steps):
        posture = Posture.of(0.1 * k, -0.05 * k, 0.01 * k - 1.0, 0.3)
        shapes = leader.shapes(posture, None) + follower.shapes(posture, (1.5 - 0.1 * k, 2.0))
    return shapes


CASES = {"none": [], "first step": _formation(1), "full trail": _formation(TRAIL_LENGTH + 3)}
STAMPS = [0, 1_999_999_999, 1_765_000_000_123_456_789]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("stamp", STAMPS)
def test_the_bytes_are_those_rosbags_serializes_the_message_to(case: str, stamp: int) -> None:
    assert marker_array_cdr(stamp, CASES[case]) == serialize(
        _message(ROSBAGS_KIT.make, stamp, CASES[case]))


@pytest.mark.parametrize("case", CASES)
def test_the_bytes_are_rclpys_but_for_the_padding_rclpy_leaves_uninitialised(case: str) -> None:
    theirs = serialize_message(_message(RclpyKit().make, STAMPS[1], CASES[case]))
    ours = marker_array_cdr(STAMPS[1], CASES[case])
    assert_rclpy_bytes_but_for_padding(theirs, ours, 8)


def test_a_marker_reads_back_through_rosbags_with_its_pose_and_trail() -> None:
    shapes = _formation(4)
    array: Any = TYPESTORE.deserialize_cdr(marker_array_cdr(STAMPS[2], shapes),
                                           MARKER_ARRAY_TYPE)
    assert [(m.ns, m.id, m.type) for m in array.markers] == [
        (s.robot, s.marker_id, s.kind) for s in shapes]
    trail = array.markers[2]
    assert [(p.x, p.y) for p in trail.points] == list(shapes[2].points)
    wheel = array.markers[1].pose.orientation
    assert 2.0 * math.atan2(wheel.z, wheel.w) == pytest.approx(shapes[1].yaw)
    assert array.markers[0].header.stamp.sec == STAMPS[2] // 10**9

