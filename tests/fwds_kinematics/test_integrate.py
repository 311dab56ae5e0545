"""RK4 with zero-order-hold inputs, actuator limits and jamming (integrate.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.integrate import advance, rk4_step, saturate
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from tests.support.kinematics_support import WHEELBASE, car_rhs, state_after, steady_inputs

LIMITS = Limits()


def held_inputs(t: float) -> tuple[float, float]:
    """Sinusoidal inputs, sampled once per step and held over it."""
    return 1.0 + 0.5 * math.sin(0.7 * t), 0.4 * math.sin(1.3 * t) + 0.1 * math.cos(3.1 * t)


@pytest.mark.parametrize("kind", list(ModelKind))
def test_rk4_with_zero_order_hold_agrees_with_an_adaptive_solver_over_ten_seconds(
    kind: ModelKind,
) -> None:
    robot = RobotParams(kind, WHEELBASE)
    dt, steps = 0.01, 1000
    posture = Posture.of(0.5, -0.3, 0.2, 0.1)
    exact = np.array([0.5, -0.3, 0.2, 0.1])
    worst, travelled = 0.0, 0.0
    for k in range(steps):
        nu, omega = held_inputs(k * dt)
        step = advance(robot, posture, DriveInput.of(nu, omega), dt)
        assert not bool(step.saturated)
        assert not bool(step.jammed)
        posture = step.posture
        held = car_rhs(kind, steady_inputs(nu, omega), WHEELBASE)
        after = state_after(held, exact, dt, rtol=1e-10, atol=1e-12)
        travelled += math.hypot(float(after[0]) - exact[0], float(after[1]) - exact[1])
        exact = after
        worst = max(worst, math.hypot(float(posture.x) - exact[0], float(posture.y) - exact[1]))
    assert worst < 1e-6
    assert abs(float(posture.theta) - exact[2]) < 1e-6
    assert abs(float(posture.phi) - exact[3]) < 1e-9
    # the run went somewhere: about 10 m of travel
    assert travelled > 8.0


@pytest.mark.parametrize("kind", list(ModelKind))
def test_rk4_error_falls_as_the_fourth_power_of_the_step(kind: ModelKind) -> None:
    model = MODELS[kind]
    start = Posture.of(0.0, 0.0, 0.3, 0.4)
    command = DriveInput.of(2.0, 0.8)
    driven = car_rhs(kind, steady_inputs(2.0, 0.8), WHEELBASE)
    exact = state_after(driven, start.as_array(), 0.4, rtol=1e-13, atol=1e-13)
    errors = []
    for dt in (0.1, 0.05):
        p = start
        for _ in range(round(0.4 / dt)):
            p = rk4_step(model, p, command, WHEELBASE, dt)
        errors.append(float(np.max(np.abs(p.as_array() - exact))))
    assert 10.0 < errors[0] / errors[1] < 24.0


@settings(max_examples=300, deadline=None)
@given(
    nu=st.floats(-100.0, 100.0),
    omega=st.floats(-100.0, 100.0),
    phi=st.floats(-LIMITS.max_steer, LIMITS.max_steer),
    dt=st.floats(1e-3, 0.1),
)
def test_saturate_clips_speed_and_steering_rate_and_stops_phi_at_its_limit(
    nu: float, omega: float, phi: float, dt: float
) -> None:
    out = saturate(DriveInput.of(nu, omega), np.asarray(phi), LIMITS, dt)
    applied_nu, applied_omega = float(out.command.nu), float(out.command.omega)
    assert abs(applied_nu) <= LIMITS.max_speed
    assert abs(applied_omega) <= LIMITS.max_steer_rate + 1e-12
    assert abs(phi + applied_omega * dt) <= LIMITS.max_steer + 1e-12
    # a command within every limit is passed through untouched, and only that one
    within = (abs(nu) <= LIMITS.max_speed and abs(omega) <= LIMITS.max_steer_rate
              and abs(phi + omega * dt) <= LIMITS.max_steer)
    if within:
        assert applied_nu == nu
        assert abs(applied_omega - omega) <= 1e-12
        assert not bool(out.saturated)
    else:
        assert bool(out.saturated)
    # clipping never reverses a command's sign
    assert applied_nu * nu >= 0.0


@settings(max_examples=100, deadline=None)
@given(
    phi=st.floats(-2.0, 2.0),
    omega=st.floats(-100.0, 100.0),
    dt=st.floats(1e-3, 0.1),
)
def test_saturate_never_exceeds_the_steering_rate_limit_even_from_a_posture_past_max_steer(
    phi: float, omega: float, dt: float
) -> None:
    # A posture past the steering stop (e.g. an initial condition) must be brought back at the
    # actuator's rate, not in one step at an arbitrary rate.
    out = saturate(DriveInput.of(0.0, omega), np.asarray(phi), LIMITS, dt)
    assert abs(float(out.command.omega)) <= LIMITS.max_steer_rate + 1e-9


@pytest.mark.parametrize(
    ("nu", "omega"),
    [(math.nan, 0.1), (0.5, math.nan), (math.inf, 0.0), (0.2, -math.inf), (math.nan, math.nan)],
)
def test_a_non_finite_command_becomes_a_stop(nu: float, omega: float) -> None:
    out = saturate(DriveInput.of(nu, omega), np.asarray(0.3), LIMITS, 0.01)
    assert float(out.command.nu) == 0.0
    assert float(out.command.omega) == 0.0
    assert bool(out.saturated)
    robot = RobotParams(ModelKind.FWDS, WHEELBASE)
    start = Posture.of(1.0, 2.0, 0.3, 0.2)
    step = advance(robot, start, DriveInput.of(nu, omega), 0.01)
    assert np.array_equal(step.posture.as_array(), start.as_array())


def test_saturate_applies_elementwise_over_a_batch() -> None:
    nu = np.array([0.5, 50.0, -50.0, math.nan])
    omega = np.array([0.1, 0.1, -20.0, 0.0])
    out = saturate(DriveInput.of(nu, omega), np.zeros(4), LIMITS, 0.01)
    assert out.command.nu.shape == (4,)
    np.testing.assert_array_equal(out.command.nu, [0.5, 10.0, -10.0, 0.0])
    np.testing.assert_array_equal(out.saturated, [False, True, True, True])


def test_a_jammed_conventional_car_does_not_move_while_an_fwds_car_in_the_same_posture_does(
) -> None:
    start = Posture.of(1.0, 2.0, 0.4, float(np.deg2rad(86.0)))
    command = DriveInput.of(1.0, -0.5)
    dt = 0.01
    conventional = advance(RobotParams(ModelKind.CONVENTIONAL, WHEELBASE), start, command, dt)
    assert bool(conventional.jammed)
    assert float(conventional.posture.x) == float(start.x)
    assert float(conventional.posture.y) == float(start.y)
    assert float(conventional.posture.theta) == float(start.theta)
    # the steering still turns
    assert np.isclose(float(conventional.posture.phi), float(start.phi) - 0.5 * dt)
    fwds = advance(RobotParams(ModelKind.FWDS, WHEELBASE), start, command, dt)
    assert not bool(fwds.jammed)
    moved = math.hypot(float(fwds.posture.x - start.x), float(fwds.posture.y - start.y))
    assert np.isclose(moved, 1.0 * dt, rtol=1e-3)
    assert float(fwds.posture.theta) > float(start.theta)


def test_a_conventional_car_past_the_jam_angle_without_drive_is_not_jammed() -> None:
    start = Posture.of(0.0, 0.0, 0.0, float(np.deg2rad(87.0)))
    step = advance(RobotParams(ModelKind.CONVENTIONAL, WHEELBASE), start, DriveInput.of(0.0, -1.0),
                   0.01)
    assert not bool(step.jammed)
    assert float(step.posture.phi) < float(start.phi)


def _tight_turn(kind: ModelKind) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Drive at 1 m/s while steering hard left to the stop: jam flags, path length, max |phi|."""
    robot = RobotParams(kind, WHEELBASE)
    posture = Posture.of(0.0, 0.0, 0.0, 0.0)
    dt = 0.01
    jams, travelled, steer = [], [], []
    for _ in range(300):
        step = advance(robot, posture, DriveInput.of(1.0, 1.0), dt)
        jams.append(bool(step.jammed))
        travelled.append(math.hypot(float(step.posture.x - posture.x),
                                    float(step.posture.y - posture.y)))
        steer.append(abs(float(step.posture.phi)))
        posture = step.posture
    return np.array(jams), np.array(travelled), np.array(steer)


def test_over_a_tight_turn_the_conventional_car_jams_where_the_fwds_car_does_not() -> None:
    jams_c, moved_c, steer_c = _tight_turn(ModelKind.CONVENTIONAL)
    jams_f, moved_f, steer_f = _tight_turn(ModelKind.FWDS)
    assert np.max(steer_c) <= LIMITS.max_steer + 1e-12
    assert np.max(steer_f) <= LIMITS.max_steer + 1e-12
    assert jams_c.any()
    first = int(np.argmax(jams_c))
    # it jams once the wheel passes the jam angle, and its body stops there
    assert np.all(jams_c[first:])
    assert np.all(moved_c[first:] == 0.0)
    assert not jams_f.any()
    # the FWDS car keeps rolling at its wheel speed (1 m/s) all the way to the steering stop
    assert np.all(moved_f > 0.0099)


@settings(max_examples=300, deadline=None)
@given(
    nu=st.floats(-100.0, 100.0),
    omega=st.floats(-100.0, 100.0),
    phi=st.floats(-2.0, 2.0),
    dt=st.floats(1e-3, 0.1),
)
def test_saturate_is_idempotent(nu: float, omega: float, phi: float, dt: float) -> None:
    once = saturate(DriveInput.of(nu, omega), np.asarray(phi), LIMITS, dt)
    twice = saturate(once.command, np.asarray(phi), LIMITS, dt)
    assert float(twice.command.nu) == float(once.command.nu)
    assert float(twice.command.omega) == float(once.command.omega)
    assert not bool(twice.saturated)
