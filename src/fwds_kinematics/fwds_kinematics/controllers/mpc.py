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
steering rate no further than the steering stop over one control period. Ipopt solves it
(:data:`IPOPT`), warm-started from the previous plan moved on by the control period; a solve
that fails, stops at ``max_iter`` iterations (an iteration count, so that lockstep equals
batch) or runs past a wall-time budget (a realtime controller's: :data:`BUDGET_SHARE` of its
period) falls back to the front-point law for that step, counted in the controller's state.

**Clear of the others.** With the safety filter on, the plan also keeps each of the car's two
footprint discs (:func:`fwds_kinematics.safety.discs`) clear of every other robot's discs,
each predicted over the horizon from its broadcast inputs, and of every obstacle, by the
filter's margin (plus a neighbour's widening for an old posture). Each distance is linearised
where the warm start puts the disc at that knot: the disc keeps to the half-plane facing it
across the line to the other's disc centre, or through the obstacle's nearest point
(:func:`fwds_kinematics.obstacles.nearest`; the whole convex obstacle lies behind it), a
conservative, linear-in-position constraint. Knot k asks ``h_k >= exp(-gamma t_k) h_0``, h the
clearance beyond the margin and h_0 its value now: the filter's barrier over the horizon, so
a plan approaches no faster than the filter lets the car, and one already too close backs
out at that rate. Each half-plane has a slack >= 0 that costs :data:`SLACK_WEIGHT` a metre, so
the problem always has a solution: a plan that can keep every clearance keeps it (the penalty
is exact), one that cannot comes as near as it can. The filter still acts after the planner:
what the plan cannot keep, it does.

CasADi is imported when an ``mpc`` follower first solves, never by the other laws. One
scenario at a time: the state is a single car's (no batch shape).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from fwds_kinematics.arrays import FloatArray
from fwds_kinematics.formation import LeaderMotion, Slot, target_point
from fwds_kinematics.integrate import rk4_step
from fwds_kinematics.models import MODELS
from fwds_kinematics.obstacles import nearest
from fwds_kinematics.prediction import predict
from fwds_kinematics.safety import Surroundings, disc_centres, discs
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams

BUDGET_SHARE = 0.8
"""The share of its control period a realtime controller gives a solve: past it the step
falls back, so that the command still goes out within the period."""
SLACK_WEIGHT = 1e3
"""The cost of a metre short of a clearance (an exact penalty: a plan that can keep every
clearance keeps it; one that cannot comes as near as it can, and the filter does the rest)."""
INSIDE = 1.0 - 1e-6
"""The share of each limit the plan may use: Ipopt meets a constraint to its tolerance, and a
command a tolerance past the limit would be clipped."""


IPOPT: dict[str, Any] = {
    "print_level": 0, "sb": "yes", "tol": 1e-9, "acceptable_tol": 1e-6, "acceptable_iter": 3,
    "bound_relax_factor": 0.0, "honor_original_bounds": "yes", "mu_strategy": "adaptive"}
"""Ipopt's options (but the iteration budget, a gain). Solved tight: a plan solved to 1e-6
moves by 1e-7 when an input moves by its last bit (a heading read from a quaternion, a speed
from a velocity), so a lockstep run over DDS, whose inputs come off the wire, drifts from the
batch run; solved to 1e-9 the two agree to 1e-12, and it takes no longer."""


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
          plan: MpcPlan, dt: float, around: Surroundings | None = None,
          budget: float | None = None) -> MpcStep:
    """The plan from ``posture`` (floats) to the knots ``wanted`` (:func:`targets`), over a
    control period ``dt`` (s), clear of ``around`` (see the module) where given, within
    ``budget`` s of wall time where given (past it, the step falls back)."""
    horizon = gains.steps
    others = 0 if around is None else _count(around)
    # The discs' look-ahead shapes only the half-planes: without any, one problem serves.
    lookahead = around.spec.lookahead if around is not None and others else 0.0
    problem = _problem(robot.model, robot.wheelbase, horizon, gains.step, gains.iterations,
                       lookahead, others, budget)
    limits = robot.limits
    speed, rate, steer = (INSIDE * limits.max_speed, INSIDE * limits.max_steer_rate,
                          INSIDE * limits.max_steer)
    phi = float(posture.phi)
    lower = np.tile([[-speed], [-rate]], (1, horizon))
    upper = np.tile([[speed], [rate]], (1, horizon))
    # The first rate as saturate's steering stop takes it over one control period.
    lower[1, 0] = max(-rate, min(0.0, (-steer - phi) / dt))
    upper[1, 0] = min(rate, max(0.0, (steer - phi) / dt))
    start = _warm(plan.inputs, horizon, lower, upper, dt / gains.step)
    now = np.array([float(posture.x), float(posture.y), float(posture.theta), phi])
    weights = [gains.q_position, gains.q_heading, gains.r_speed, gains.r_steer_rate]
    parameters: list[FloatArray] = [now, wanted.ravel(order="F"), np.array(weights)]
    lbg, ubg = np.full(horizon, -steer), np.full(horizon, steer)
    if around is not None and others:
        knots = np.asarray(problem.rollout(start, now))
        normals, bounds = clearances(around, robot, posture, knots, gains)
        parameters.append(normals.ravel(order="F"))
        lbg, ubg = np.concatenate([lbg, bounds]), np.concatenate([ubg, np.full(bounds.size,
                                                                               np.inf)])
    began = time.perf_counter()
    # Each half-plane's slack (see the module), from zero.
    slack = np.zeros(2 * others * horizon)
    answer = problem.solver(x0=np.concatenate([start.ravel(order="F"), slack]),
                            p=np.concatenate(parameters),
                            lbx=np.concatenate([lower.ravel(order="F"), slack]),
                            ubx=np.concatenate([upper.ravel(order="F"), slack + np.inf]),
                            lbg=lbg, ubg=ubg)
    seconds = time.perf_counter() - began
    stats = problem.solver.stats()
    inputs = np.asarray(answer["x"])[:2 * horizon].reshape((2, horizon), order="F")
    solved = bool(stats["success"]) and bool(np.all(np.isfinite(inputs)))
    if not solved:
        return MpcStep(float("nan"), float("nan"), True, seconds,
                       MpcPlan(None, plan.fallbacks + 1))
    return MpcStep(float(inputs[0, 0]), float(inputs[1, 0]), False, seconds,
                   MpcPlan(inputs, plan.fallbacks))


def _count(around: Surroundings) -> int:
    """How many things each of the car's discs keeps clear of at a knot: every other
    robot's two discs and every obstacle."""
    return 2 * len(around.neighbours) + len(around.obstacles)


def clearances(around: Surroundings, robot: RobotParams, posture: Posture, knots: FloatArray,
               gains: MpcGains) -> tuple[FloatArray, FloatArray]:
    """The half-planes each of the car's discs keeps to at each knot: unit normals (shape
    (2, R)) and lower bounds (R,) of ``normal . centre >= bound``, R = 2 N
    :func:`_count`, in the order knot, own disc (front, rear), other robot's disc (by name,
    front then rear) or obstacle. ``knots`` (4, N) is the warm start's rollout, where each
    distance is linearised (see the module)."""
    spec, horizon, others = around.spec, gains.steps, _count(around)
    normals = np.zeros((2, 2 * others * horizon))
    bounds = np.empty(2 * others * horizon)
    neighbours = sorted(around.neighbours, key=lambda n: n.name)
    own_now = discs(robot, posture, spec.lookahead)
    theirs_now = [discs(n.robot, n.motion.posture, spec.lookahead) for n in neighbours]
    # Each own disc's clearance beyond the margin now, from each other disc and obstacle.
    now = [[math.hypot(a.x - b.x, a.y - b.y) - (a.radius + b.radius + spec.margin + n.widen)
            for n, their in zip(neighbours, theirs_now, strict=True) for b in their]
           + [nearest(obstacle, a.x, a.y)[2] - (a.radius + spec.margin)
              for obstacle in around.obstacles] for a in own_now]
    ahead = [n.motion for n in neighbours]
    row = 0
    for k in range(horizon):
        ahead = [predict(motion, gains.step, gains.step) for motion in ahead]
        theirs = [discs(n.robot, motion.posture, spec.lookahead)
                  for n, motion in zip(neighbours, ahead, strict=True)]
        own = discs(robot, Posture.of(*knots[:, k]), spec.lookahead)
        # The filter's barrier over the horizon: h_k >= exp(-gamma t_k) h_0.
        decay = math.exp(-spec.gamma * gains.step * (k + 1))
        for a, a_now, clearance in zip(own, own_now, now, strict=True):
            current = iter(clearance)
            for n, discs_now, discs_then in zip(neighbours, theirs_now, theirs, strict=True):
                for b_now, b in zip(discs_now, discs_then, strict=True):
                    keep = a.radius + b.radius + spec.margin + n.widen
                    normal = _unit(a.x - b.x, a.y - b.y, a_now.x - b_now.x, a_now.y - b_now.y)
                    normals[:, row] = normal
                    bounds[row] = (normal[0] * b.x + normal[1] * b.y + keep
                                   + decay * next(current))
                    row += 1
            for obstacle in around.obstacles:
                px, py, signed = nearest(obstacle, a.x, a.y)
                keep = a.radius + spec.margin
                # The obstacle lies wholly behind the half-plane through its point nearest
                # the disc (it is convex); from inside, the normal points out.
                towards = _unit(a.x - px, a.y - py, a_now.x - px, a_now.y - py)
                normal = towards if signed > 0.0 else (-towards[0], -towards[1])
                normals[:, row] = normal
                bounds[row] = normal[0] * px + normal[1] * py + keep + decay * next(current)
                row += 1
    return normals, bounds


def _unit(dx: float, dy: float, fallback_x: float, fallback_y: float) -> tuple[float, float]:
    """``(dx, dy)`` made a unit vector; ``fallback`` where it has no length, then x."""
    for ux, uy in ((dx, dy), (fallback_x, fallback_y)):
        length = math.hypot(ux, uy)
        if length > 1e-9:
            return ux / length, uy / length
    return 1.0, 0.0


def _warm(previous: FloatArray | None, horizon: int, lower: FloatArray, upper: FloatArray,
          moved: float) -> FloatArray:
    """The previous plan moved on by ``moved`` of a knot (the control period over the step,
    at most 1): each input blended that far towards the next (the last one repeated), within
    this step's bounds; zero inputs without one. Shifting a whole knot each period when the
    period is a tenth of one makes the first steering rate chatter from step to step."""
    if previous is None or previous.shape != (2, horizon):
        return np.clip(np.zeros((2, horizon)), lower, upper)
    share = min(1.0, moved)
    shifted = np.concatenate([previous[:, 1:], previous[:, -1:]], axis=1)
    return np.clip((1.0 - share) * previous + share * shifted, lower, upper)


@dataclass(frozen=True)
class _Problem:
    """The module's NLP for one car and horizon (``solver``), and ``rollout``: inputs
    (2, N) and start posture to the postures at the knots (4, N)."""

    solver: Any
    rollout: Any


@functools.cache
def _problem(model: ModelKind, wheelbase: float, horizon: int, step: float, max_iter: int,
             lookahead: float, others: int, budget: float | None) -> _Problem:
    """The NLP, built once per car, horizon and count of things to keep clear of: parameters
    the start posture, the knots' targets, the weights and (with ``others``) the half-planes'
    normals; decision the inputs; constraints the steering angle at each knot and (with
    ``others``) each disc's half-planes."""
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
    normals = casadi.SX.sym("normals", 2, 2 * others * horizon)
    slack = casadi.SX.sym("slack", 2 * others * horizon)
    posture = Posture(start[0], start[1], start[2], start[3])
    cost = casadi.SX(0.0)
    steering: list[Any] = []
    clear: list[Any] = []
    knots: list[Any] = []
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
        knots.append(casadi.vertcat(posture.x, posture.y, posture.theta, posture.phi))
        for cx, cy in disc_centres(posture.x, posture.y, posture.theta, posture.phi,
                                   wheelbase, lookahead, casadi):
            for _ in range(others):
                row = len(clear)
                clear.append(normals[0, row] * cx + normals[1, row] * cy + slack[row])
    parameters = [start, casadi.vec(wanted), q_position, q_heading, r_speed, r_steer_rate]
    if others:
        parameters.append(casadi.vec(normals))
    problem = {"x": casadi.vertcat(casadi.vec(inputs), slack),
               "f": cost + SLACK_WEIGHT * casadi.sum1(slack),
               "g": casadi.vertcat(*steering, *clear),
               "p": casadi.vertcat(*parameters)}
    limits = {"max_iter": max_iter} if budget is None else {"max_iter": max_iter,
                                                            "max_wall_time": budget}
    options = {"print_time": False, "ipopt": {**IPOPT, **limits}}
    rollout = casadi.Function("fwds_mpc_rollout", [inputs, start], [casadi.horzcat(*knots)])
    return _Problem(casadi.nlpsol("fwds_mpc", "ipopt", problem, options), rollout)
