"""A constrained model-predictive follower (``mpc``): the car's own model over a horizon, its
limits as constraints, the eq. (11) slot predicted from the leader's broadcast inputs.

Over ``horizon`` steps of ``step`` s (single shooting), the decision is the drive input and
steering rate ``(nu_k, omega_k)``, k = 0..N-1, each held over its step; the postures roll out
by RK4 on the car's own model (:data:`fwds_kinematics.models.MODELS`: eq. 4 for an FWDS car,
eq. 2 moved to the front point for a conventional one; the simulator's own
:func:`~fwds_kinematics.integrate.rk4_step`, evaluated on CasADi symbols). The target at
``t + k step`` is the eq. (11) point of the leader predicted that far with its broadcast
inputs held (:func:`fwds_kinematics.prediction.predict`, the links' prediction), its heading
the direction the target moves in, its speed how fast. The cost, with ``p_k`` the front point:

    sum_k=1..N  q_position |p_k - p_d,k|^2 + q_heading (1 - cos(theta_k + phi_k - psi_d,k))
              + r_speed (V_k - V_d,k)^2 + r_steer_rate omega_k^2,

``V`` the front point's speed and ``theta + phi`` the direction it moves in (either model),
``psi_d`` and ``V_d`` the target's (no weight on the steering angle itself: holding a slot on
a curve needs one). The constraints are the limits
:func:`fwds_kinematics.integrate.saturate` clips to, each a hair inside (:data:`INSIDE`) so
that a solved command never reaches the clip: ``|nu_k| <= max_speed``,
``|omega_k| <= max_steer_rate``, ``|phi_k| <= max_steer`` at every knot, and the first
steering rate no further than the steering stop over one control period. Ipopt solves it,
warm-started from the previous plan shifted a step; a solve that fails or stops at
``max_iter`` iterations (the budget: an iteration count, so that lockstep equals batch) falls
back to the front-point law for that step, counted in the controller's state.

CasADi is imported when an ``mpc`` follower first solves, never by the other laws. One
scenario at a time: the state is a single car's (no batch shape).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.formation import LeaderMotion, Slot, target_point
from fwds_kinematics.integrate import rk4_step
from fwds_kinematics.models import MODELS
from fwds_kinematics.prediction import predict
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams

INSIDE = 1.0 - 1e-6
"""The share of each limit the plan may use: Ipopt meets a constraint to its tolerance, and a
command a tolerance past the limit would be clipped."""


@dataclass(frozen=True)
class MpcGains:
    """``horizon`` (steps, rounded) of ``step`` (s); the weights ``q_position`` (1/m^2),
    ``q_heading``, ``r_speed`` (s^2/m^2) and ``r_steer_rate`` (s^2/rad^2); ``max_iter``
    (rounded), Ipopt's iterations before the fallback takes the step. Every gain is a number
    > 0, as every law's is."""

    horizon: float = 20.0
    step: float = 0.1
    q_position: float = 10.0
    q_heading: float = 1.0
    r_speed: float = 0.1
    r_steer_rate: float = 0.01
    max_iter: float = 50.0

    @property
    def steps(self) -> int:
        """The horizon in whole steps (a parameter set while running may be any number)."""
        return max(1, round(self.horizon))

    @property
    def iterations(self) -> int:
        """``max_iter`` as a whole number of iterations."""
        return max(1, round(self.max_iter))


@dataclass(frozen=True)
class MpcPlan:
    """What an mpc follower carries between steps: its last plan of inputs (shape (2, N),
    drive input and steering rate; None before the first solve, or after one that failed)
    and its steps so far whose plan could not be solved."""

    inputs: FloatArray | None = None
    fallbacks: int = 0


@dataclass(frozen=True)
class MpcStep:
    """One step's outcome: the first input planned (drive input m/s, steering rate rad/s;
    NaN where the solve failed), whether it fell back, the solve's wall time (s), and the
    plan to carry."""

    nu: float
    omega: float
    fell_back: bool
    solve_time: float
    plan: MpcPlan


def targets(leader: LeaderMotion, slot: Slot, gains: MpcGains) -> FloatArray:
    """The slot's eq. (11) point, the direction it moves in and its speed at each knot
    k = 1..N (shape (4, N)): the leader predicted ``k step`` ahead with its inputs held."""
    horizon = gains.steps
    points = np.empty((2, horizon + 2))
    ahead = leader
    points[:, 0] = target_point(ahead.posture, slot)
    for k in range(1, horizon + 2):
        ahead = predict(ahead, gains.step, gains.step)
        points[:, k] = target_point(ahead.posture, slot)
    moved = np.diff(points, axis=1)
    speed = np.hypot(moved[0], moved[1]) / gains.step
    # Where the target stands still its direction is the leader's heading.
    heading = np.where(speed > 1e-6, np.arctan2(moved[1], moved[0]),
                       float(leader.posture.theta))
    return np.vstack([points[:, 1:horizon + 1], heading[1:], speed[1:]])


def solve(gains: MpcGains, robot: RobotParams, posture: Posture, wanted: FloatArray,
          plan: MpcPlan, dt: float) -> MpcStep:
    """The plan from ``posture`` (floats) to the knots ``wanted`` (:func:`targets`), over a
    control period ``dt`` (s)."""
    horizon = gains.steps
    solver = _solver(robot.model, robot.wheelbase, horizon, gains.step, gains.iterations)
    limits = robot.limits
    speed, rate, steer = (INSIDE * limits.max_speed, INSIDE * limits.max_steer_rate,
                          INSIDE * limits.max_steer)
    phi = float(posture.phi)
    lower = np.tile([[-speed], [-rate]], (1, horizon))
    upper = np.tile([[speed], [rate]], (1, horizon))
    # The first rate as saturate's steering stop takes it over one control period.
    lower[1, 0] = max(-rate, min(0.0, (-steer - phi) / dt))
    upper[1, 0] = min(rate, max(0.0, (steer - phi) / dt))
    start = _warm(plan.inputs, horizon, lower, upper)
    weights = [gains.q_position, gains.q_heading, gains.r_speed, gains.r_steer_rate]
    parameters = np.concatenate([[float(posture.x), float(posture.y), float(posture.theta),
                                  phi], wanted.ravel(order="F"), weights])
    began = time.perf_counter()
    answer = solver(x0=start.ravel(order="F"), p=parameters, lbx=lower.ravel(order="F"),
                    ubx=upper.ravel(order="F"), lbg=-steer, ubg=steer)
    seconds = time.perf_counter() - began
    stats = solver.stats()
    inputs = np.asarray(answer["x"]).reshape((2, horizon), order="F")
    solved = bool(stats["success"]) and bool(np.all(np.isfinite(inputs)))
    if not solved:
        return MpcStep(float("nan"), float("nan"), True, seconds,
                       MpcPlan(None, plan.fallbacks + 1))
    return MpcStep(float(inputs[0, 0]), float(inputs[1, 0]), False, seconds,
                   MpcPlan(inputs, plan.fallbacks))


def _warm(previous: FloatArray | None, horizon: int, lower: FloatArray, upper: FloatArray
          ) -> FloatArray:
    """The previous plan shifted a step (its last input repeated), within this step's bounds;
    zero inputs without one."""
    if previous is None or previous.shape != (2, horizon):
        start = np.zeros((2, horizon))
    else:
        start = np.concatenate([previous[:, 1:], previous[:, -1:]], axis=1)
    return np.clip(start, lower, upper)


@functools.cache
def _solver(model: ModelKind, wheelbase: float, horizon: int, step: float, max_iter: int
            ) -> Any:
    """The NLP of the module for one car and horizon, built once: parameters the start
    posture, the knots' targets and the weights; decision the inputs; constraints the
    steering angle at each knot."""
    import casadi as typed_casadi

    # The model's numpy code runs on CasADi symbols here, which its annotations do not say.
    casadi: Any = typed_casadi
    # Numpy's functions on CasADi symbols then give CasADi expressions.
    casadi.GlobalOptions.setNumpyMode(1)
    car = MODELS[model]
    inputs = casadi.SX.sym("u", 2, horizon)
    start = casadi.SX.sym("x0", 4)
    wanted = casadi.SX.sym("target", 4, horizon)
    q_position, q_heading, r_speed, r_steer_rate = (casadi.SX.sym(name) for name in (
        "q_position", "q_heading", "r_speed", "r_steer_rate"))
    posture = Posture(start[0], start[1], start[2], start[3])
    cost = casadi.SX(0.0)
    steering = []
    for k in range(horizon):
        nu, omega = inputs[0, k], inputs[1, k]
        # The simulator's own RK4 step, on symbols.
        posture = rk4_step(car, posture, DriveInput(nu, omega), wheelbase, step)
        speed = car.front_speed(nu, posture.phi)
        cost += (q_position * ((posture.x - wanted[0, k]) ** 2
                               + (posture.y - wanted[1, k]) ** 2)
                 + q_heading * (1.0 - casadi.cos(posture.theta + posture.phi
                                                  - wanted[2, k]))
                 + r_speed * (speed - wanted[3, k]) ** 2 + r_steer_rate * omega ** 2)
        steering.append(posture.phi)
    problem = {"x": casadi.vec(inputs), "f": cost, "g": casadi.vertcat(*steering),
               "p": casadi.vertcat(start, casadi.vec(wanted), q_position, q_heading, r_speed,
                                   r_steer_rate)}
    options = {"print_time": False, "ipopt": {
        "print_level": 0, "sb": "yes", "max_iter": max_iter, "tol": 1e-6,
        "acceptable_tol": 1e-4, "acceptable_iter": 3,
        "bound_relax_factor": 0.0, "honor_original_bounds": "yes",
        "mu_strategy": "adaptive"}}
    return casadi.nlpsol("fwds_mpc", "ipopt", problem, options)
