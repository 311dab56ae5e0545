"""What a robot's markers show: body, front wheel, a bounded trail and a follower's target."""

from __future__ import annotations

import pytest

from fwds_kinematics.state import Posture
from fwds_sim.wire.markers import (
    ARROW,
    BODY_ID,
    LINE_STRIP,
    SPHERE,
    TARGET_ID,
    TRAIL_ID,
    TRAIL_LENGTH,
    WHEEL_ID,
    Artist,
    robot_colours,
)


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


def test_the_leader_has_its_colour_and_the_palette_repeats_for_many_followers() -> None:
    colours = robot_colours(8)
    assert len(colours) == 9
    assert colours[0] not in colours[1:]
    assert colours[1] == colours[7]
