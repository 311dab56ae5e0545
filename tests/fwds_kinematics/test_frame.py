"""Frame rotation and frame choice for the chained form (frame.py)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from fwds_kinematics import frame
from fwds_kinematics.angles import wrap
from fwds_kinematics.frame import choose_frame, rotate
from fwds_kinematics.state import Posture
from tests.support.kinematics_support import angles, postures_within

postures = postures_within(reach=100.0, steering=math.pi)


def heading_gap(a: float, b: float) -> float:
    return abs(float(wrap(np.asarray(a - b))))


@settings(max_examples=300, deadline=None)
@given(p=postures, q=postures, beta=st.floats(-10.0, 10.0))
def test_rotate_preserves_distances_relative_headings_and_steering(
    p: Posture, q: Posture, beta: float
) -> None:
    b = np.asarray(beta)
    rp, rq = rotate(p, b), rotate(q, b)
    before = math.hypot(float(p.x - q.x), float(p.y - q.y))
    after = math.hypot(float(rp.x - rq.x), float(rp.y - rq.y))
    assert math.isclose(after, before, rel_tol=1e-12, abs_tol=1e-9)
    assert math.isclose(math.hypot(float(rp.x), float(rp.y)), math.hypot(float(p.x), float(p.y)),
                        rel_tol=1e-12, abs_tol=1e-9)
    assert heading_gap(float(rp.theta - rq.theta), float(p.theta - q.theta)) < 1e-9
    assert float(rp.phi) == float(p.phi)
    assert -math.pi <= float(rp.theta) < math.pi


@settings(max_examples=300, deadline=None)
@given(p=postures, beta=st.floats(-10.0, 10.0))
def test_rotate_expresses_the_heading_direction_in_the_rotated_axes(
    p: Posture, beta: float
) -> None:
    # A point one metre ahead along the heading stays one metre ahead along the new heading.
    ahead = Posture.of(float(p.x) + math.cos(float(p.theta)), float(p.y) + math.sin(float(p.theta)),
                       0.0, 0.0)
    rp, ra = rotate(p, np.asarray(beta)), rotate(ahead, np.asarray(beta))
    assert math.isclose(float(ra.x - rp.x), math.cos(float(rp.theta)), abs_tol=1e-9)
    assert math.isclose(float(ra.y - rp.y), math.sin(float(rp.theta)), abs_tol=1e-9)


@settings(max_examples=200, deadline=None)
@given(p=postures, a=st.floats(-5.0, 5.0), b=st.floats(-5.0, 5.0))
def test_rotations_compose_and_invert(p: Posture, a: float, b: float) -> None:
    twice = rotate(rotate(p, np.asarray(a)), np.asarray(b))
    once = rotate(p, np.asarray(a + b))
    assert math.isclose(float(twice.x), float(once.x), abs_tol=1e-9)
    assert math.isclose(float(twice.y), float(once.y), abs_tol=1e-9)
    assert heading_gap(float(twice.theta), float(once.theta)) < 1e-9
    back = rotate(rotate(p, np.asarray(a)), np.asarray(-a))
    np.testing.assert_allclose([float(back.x), float(back.y)], [float(p.x), float(p.y)],
                               atol=1e-9)


@settings(max_examples=500, deadline=None)
@given(beta=angles, theta=angles, theta_d=angles)
def test_choose_frame_keeps_both_headings_within_its_window_after_a_switch(
    beta: float, theta: float, theta_d: float
) -> None:
    new, switched = choose_frame(np.asarray(beta), np.asarray(theta), np.asarray(theta_d))
    b = float(new)
    half = 0.5 * heading_gap(theta, theta_d)
    if bool(switched):
        # re-centred: both headings equally far from the new frame, half their gap
        assert math.isclose(heading_gap(theta, b), half, abs_tol=1e-9)
        assert math.isclose(heading_gap(theta_d, b), half, abs_tol=1e-9)
    else:
        assert b == beta
        # kept: both inside the hysteresis window, which stays short of the singularity
        window = max(frame.SWITCH_WINDOW, half + frame.SWITCH_MARGIN)
        assert heading_gap(theta, b) <= window + 1e-12
        assert heading_gap(theta_d, b) <= window + 1e-12
        assert heading_gap(theta, b) < math.pi / 2
        assert heading_gap(theta_d, b) < math.pi / 2
    # when the headings are within 70 deg of each other, both end within 45 deg of the frame
    if heading_gap(theta, theta_d) <= math.radians(70.0):
        assert heading_gap(theta, b) <= frame.SWITCH_WINDOW + 1e-12
        assert heading_gap(theta_d, b) <= frame.SWITCH_WINDOW + 1e-12


@settings(max_examples=500, deadline=None)
@given(beta=angles, theta=angles, gap=st.floats(-math.radians(170.0), math.radians(170.0)))
@example(beta=math.radians(78.0), theta=0.0, gap=math.radians(170.0))
def test_choose_frame_never_leaves_a_heading_at_the_chain_singularity(
    beta: float, theta: float, gap: float
) -> None:
    # Whenever some frame holds both headings strictly inside +-90 deg (the chain's domain,
    # here with 5 deg to spare), the frame chosen must do so too: cos(theta') must not vanish.
    theta_d = float(wrap(np.asarray(theta + gap)))
    new, _ = choose_frame(np.asarray(beta), np.asarray(theta), np.asarray(theta_d))
    assert heading_gap(theta, float(new)) < math.pi / 2
    assert heading_gap(theta_d, float(new)) < math.pi / 2


@settings(max_examples=200, deadline=None)
@given(beta=angles, theta=angles, sign=st.sampled_from([-1.0, 1.0]))
def test_no_chattering_with_headings_150_degrees_apart(
    beta: float, theta: float, sign: float
) -> None:
    theta_d = float(wrap(np.asarray(theta + sign * math.radians(150.0))))
    b = np.asarray(beta)
    switches = 0
    for _ in range(20):
        b, switched = choose_frame(b, np.asarray(theta), np.asarray(theta_d))
        switches += int(bool(switched))
    assert switches <= 1


@settings(max_examples=200, deadline=None)
@given(beta=angles, theta=angles, theta_d=angles)
@example(beta=0.0, theta=1.0, theta_d=-2.0)
def test_choose_frame_is_idempotent_and_reports_a_switch_only_when_the_frame_changes(
    beta: float, theta: float, theta_d: float
) -> None:
    # Even with headings more than 170 deg apart (no frame holds both inside the window) the
    # frame chosen does not move on a second call, so no switch may be reported: the
    # follower's frame_switches diagnostic would otherwise count one every control step.
    assume(heading_gap(theta, theta_d) < math.pi - 1e-6)
    first, _ = choose_frame(np.asarray(beta), np.asarray(theta), np.asarray(theta_d))
    second, switched = choose_frame(first, np.asarray(theta), np.asarray(theta_d))
    assert float(second) == float(first)
    assert not bool(switched)


def test_frame_follows_a_car_driving_circles_with_few_switches() -> None:
    # Both headings turn together through two full turns, 20 deg apart.
    headings = np.linspace(0.0, 4.0 * math.pi, 4001)
    beta = np.asarray(0.0)
    switches = 0
    for h in headings:
        beta, switched = choose_frame(beta, np.asarray(h), np.asarray(h + math.radians(20.0)))
        switches += int(bool(switched))
        assert heading_gap(float(h), float(beta)) <= frame.SWITCH_WINDOW + 1e-9
    # at least one switch per 90 deg turned, at most one per 10 deg
    assert 8 <= switches <= 72


def test_choose_frame_works_elementwise_on_a_batch() -> None:
    beta = np.zeros(3)
    theta = np.array([0.1, 1.2, -2.0])
    theta_d = np.array([0.2, 1.0, -2.2])
    new, switched = choose_frame(beta, theta, theta_d)
    np.testing.assert_array_equal(switched, [False, True, True])
    assert float(new[0]) == 0.0
    np.testing.assert_allclose(new[1:], [1.1, -2.1], atol=1e-12)
