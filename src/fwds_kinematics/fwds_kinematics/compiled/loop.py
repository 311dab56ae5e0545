"""The compiled closed loop: the leader's driver, one follower control step and the batch
simulator's step order, for one scenario or a batch of them over the cores.

The same semantics as :func:`fwds_kinematics.batch.simulate` (its docstring gives the step
order): step ``k`` at ``t = k dt``, the leader's driver commands from posture ``k``, each
follower answers posture ``k`` every ``control_every`` steps, then every car advances by
``dt`` (:func:`fwds_kinematics.compiled.kinematics.advance`).

Inputs, all float64:

- ``leader_car`` (CAR_FIELDS,) and ``segments`` (S, 5): ``(kind, a, b, c, duration)`` with kind
  CONSTANT ``(nu, omega)``, CIRCLE ``(speed, radius, sign)``, STRAIGHT ``(speed)``, EIGHT
  ``(speed, period)``;
- ``followers`` (F, FOLLOWER_FIELDS): the car, then ``law``, ``reference`` (0 feasible, 1 eq11)
  and four gains (:mod:`fwds_kinematics.compiled.laws`);
- ``slots`` (F, 4): ``(l, varphi, l', varphi')`` (m, rad, m/s, rad/s), each lane's, held for
  the run, unless ``plan`` (K + 1, F, 4), shared by the lanes, gives them step by step (a
  scenario's events, :mod:`fwds_kinematics.reshape`; no rows: no plan); likewise ``rows``
  (K + 1, F, FOLLOWER_FIELDS) the followers' rows step by step when their gains change
  (:mod:`fwds_kinematics.retune`); ``sources`` and ``order`` (K + 1, F), int64: whom each
  follower follows at each step (-1 the leader, ``j`` follower ``j``) and the order they
  answer in (:mod:`fwds_kinematics.chains`); ``leader0`` (4,) and ``followers0`` (F, 4):
  initial postures (m, rad).

Outputs: ``leader_out`` (LEADER_CHANNELS, K + 1, L) and ``follower_out`` (F,
FOLLOWER_CHANNELS, K + 1, L) for L scenarios (lanes), one series per channel (names below),
flags as 0.0 / 1.0.
"""

from __future__ import annotations

import math

import numpy as np

from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.compiled.jit import kernel, parallel_kernel, prange
from fwds_kinematics.compiled.kinematics import (
    CAR_FIELDS,
    MAX_SPEED,
    MAX_STEER,
    MAX_STEER_RATE,
    MODEL,
    WHEELBASE,
    advance,
    circular_mean,
    drive_speed,
    front_speed,
    is_finite,
    jammed,
    saturate,
    wrap,
    yaw_rate_slope,
)
from fwds_kinematics.compiled.laws import BACKSTEPPING, CASCADE, run_law
from fwds_kinematics.compiled.reference import (
    choose_frame,
    feasible_reference,
    rotate,
    start_trailer,
    target_point,
)
from fwds_kinematics.follower import BLOW_UP_FACTOR
from fwds_kinematics.leader import BESSEL_J0_FIRST_ZERO

CONSTANT, CIRCLE, STRAIGHT, EIGHT = range(4)
LAW, REFERENCE, GAINS = CAR_FIELDS, CAR_FIELDS + 1, CAR_FIELDS + 2
FOLLOWER_FIELDS = CAR_FIELDS + 6
FEASIBLE, EQ11 = range(2)

CAR_CHANNELS = ("p_x", "p_y", "p_theta", "p_phi", "nu", "omega", "saturated", "jammed")
FOLLOWER_CHANNELS = (*CAR_CHANNELS, "r_x", "r_y", "r_theta", "r_phi", "position_error",
                     "heading_error", "frame_switches", "guarded", "blown_up",
                     "f_inside_turning_radius", "f_steering_beyond_limit", "f_stalled",
                     "diverged", "car_saturated")
LEADER_OUT_CHANNELS = (*CAR_CHANNELS, "car_saturated")
LEADER_CHANNELS = len(LEADER_OUT_CHANNELS)
FOLLOWER_CHANNELS_COUNT = len(FOLLOWER_CHANNELS)


@kernel
def leader_input(segments: FloatArray, car: FloatArray, phi: float, t: float, dt: float,
                 two: float, scalar: bool) -> tuple[float, float]:
    """:func:`fwds_kinematics.leader.leader_input`: the profile's command at ``t`` (s)."""
    start = 0.0
    index = segments.shape[0] - 1
    for j in range(segments.shape[0] - 1):
        if t < start + segments[j, 4]:
            index = j
            break
        start += segments[j, 4]
    elapsed = t - start
    kind = segments[index, 0]
    if kind == CONSTANT:
        return segments[index, 1], segments[index, 2]
    speed = segments[index, 1]
    if kind == CIRCLE:
        psi_rate = segments[index, 3] * speed / segments[index, 2]
    elif kind == STRAIGHT:
        psi_rate = 0.0
    else:
        rate = 2.0 * math.pi / segments[index, 2]
        psi_rate = BESSEL_J0_FIRST_ZERO * rate * math.sin(rate * elapsed)
    nu = drive_speed(car, speed, phi)
    slope = yaw_rate_slope(car, nu, phi, two, scalar)
    return nu, (psi_rate - speed * math.sin(phi) / car[WHEELBASE]) / (1.0 + 0.5 * dt * slope)


@kernel
def follower_start(spec: FloatArray, slot: FloatArray, lth: float, lph: float,
                   lspeed: float, lomega: float, ld: float, lmodel: float, theta: float,
                   two: float, scalar: bool) -> tuple[float, float, float]:
    """:func:`fwds_kinematics.follower.start`: the trailer ``(theta_d, psi_d)`` and the frame
    angle ``beta`` (rad) at the follower's first leader posture (the leader's heading,
    steering, front-point speed, steering rate, wheelbase and model; the own heading), on
    ``slot`` = ``(l, varphi, l', varphi')``."""
    if spec[REFERENCE] == FEASIBLE:
        theta_d, psi_d = start_trailer(lth, lph, lspeed, lomega, ld, lmodel, slot[0], slot[1],
                                       slot[2], slot[3], spec[WHEELBASE], two, scalar)
    else:
        theta_d, psi_d = lth, lth + lph
    return theta_d, psi_d, circular_mean(theta, theta_d)


@kernel
def follower_control(spec: FloatArray, slot: FloatArray, lx: float, ly: float,
                     lth: float, lph: float, lspeed: float, lomega: float, ld: float,
                     lmodel: float, x: float, y: float, th: float, ph: float, theta_d: float,
                     psi_d: float, beta: float, diverged: bool, control_dt: float,
                     divergence_distance: float, two: float, scalar: bool
                     ) -> tuple[float, float, float, float, float, bool, bool, bool, float,
                                float, float, float, float, float, bool, bool, bool, bool,
                                bool, bool]:
    """:func:`fwds_kinematics.follower.control`, one step of ``control_dt`` (s) on ``slot``
    = ``(l, varphi, l', varphi')`` from the memory ``(theta_d, psi_d, beta, diverged)``.
    Returns the command ``(nu, omega)``, the next memory ``(theta_d, psi_d, beta)``, whether
    the frame switched, ``diverged``, whether the limits cut the command, and the report: the
    reference ``(x, y, theta, phi)``, position and heading errors, guarded, blown up, not
    finite, inside the turning radius, steering beyond its limit, stalled."""
    law = int(spec[LAW])
    fd = spec[WHEELBASE]
    if spec[REFERENCE] == FEASIBLE:
        (rx, ry, rth, rph, nu_d, omega_d, psi_rate_d, theta_d, psi_d,
         inside, beyond, stalled) = feasible_reference(
            lx, ly, lth, lph, lspeed, lomega, ld, lmodel, slot[0], slot[1], slot[2], slot[3],
            theta_d, psi_d, fd, spec[MAX_STEER], control_dt, two, scalar)
    else:
        rx, ry = target_point(lx, ly, lth, slot[0], slot[1])
        rth, rph = lth, lph
        nu_d, omega_d = lspeed, lomega
        psi_rate_d = lspeed * math.sin(lph) / ld + lomega
        inside, beyond, stalled = False, False, False
    switched = False
    if law in (BACKSTEPPING, CASCADE):
        beta, switched = choose_frame(beta, th, rth)
        sx, sy, sth = rotate(x, y, th, beta)
        qx, qy, qth = rotate(rx, ry, rth, beta)
        speed, omega, guarded = run_law(law, sx, sy, sth, ph, qx, qy, qth, rph, nu_d, omega_d,
                                        psi_rate_d, fd, spec[GAINS:], two, scalar)
    else:
        speed, omega, guarded = run_law(law, x, y, th, ph, rx, ry, rth, rph, nu_d, omega_d,
                                        psi_rate_d, fd, spec[GAINS:], two, scalar)
    nu = drive_speed(spec, speed, ph)
    not_finite = not is_finite(nu) or not is_finite(omega)
    blown_up = (not_finite or abs(nu) > BLOW_UP_FACTOR * spec[MAX_SPEED]
                or abs(omega) > BLOW_UP_FACTOR * spec[MAX_STEER_RATE])
    lim_nu, lim_omega, limited = saturate(nu, omega, ph, spec, control_dt)
    error = math.hypot(x - rx, y - ry)
    diverged = diverged or not_finite or error > divergence_distance
    return (0.0 if diverged else lim_nu, 0.0 if diverged else lim_omega, theta_d, psi_d, beta,
            switched, diverged, limited, rx, ry, rth, rph, error, wrap(th - rth), guarded,
            blown_up, not_finite, inside, beyond, stalled)


@kernel
def simulate_block(leader_car: FloatArray, segments: FloatArray, followers: FloatArray,
                   slots: FloatArray, plan: FloatArray, rows: FloatArray,
                   sources: IntArray, order: IntArray,
                   leader0: FloatArray, followers0: FloatArray, dt: float, steps: int,
                   control_every: int,
                   divergence_distance: float, leader_out: FloatArray,
                   follower_out: FloatArray, two: float, scalar: bool) -> None:
    """Run L independent scenarios (lanes) side by side for ``steps`` steps: ``slots``
    (L, F, 4), ``leader0`` (L, 4), ``followers0`` (L, F, 4), the outputs with a trailing lane
    axis, written sample by sample across the lanes."""
    lanes, count = leader0.shape[0], followers.shape[0]
    lead = leader0.copy()
    pose = followers0.copy()
    after = followers0.copy()
    # Per lane and follower: trailer (theta_d, psi_d), beta, frame switches, diverged, held
    # command (nu, omega), held report (reference posture, errors, flags) and its saturation.
    trailer = np.zeros((lanes, count, 2))
    beta = np.zeros((lanes, count))
    switches = np.zeros((lanes, count))
    diverged = np.zeros((lanes, count), dtype=np.bool_)
    command = np.zeros((lanes, count, 2))
    report = np.zeros((lanes, count, 11))
    held_saturated = np.zeros((lanes, count), dtype=np.bool_)
    control_dt = dt * control_every
    lmodel, ld = leader_car[MODEL], leader_car[WHEELBASE]
    for k in range(steps + 1):
        t = k * dt
        for n in range(lanes):
            _step(leader_car, segments, followers, slots[n], plan, rows, sources[k], order[k],
                  lead[n], pose[n], after[n], trailer[n], beta[n], switches[n], diverged[n],
                  command[n], report[n],
                  held_saturated[n], k, t, dt, control_dt, control_every, divergence_distance,
                  lmodel, ld, leader_out, follower_out, n, two, scalar)


@kernel
def _step(leader_car: FloatArray, segments: FloatArray, followers: FloatArray,
          slots: FloatArray, plan: FloatArray, rows: FloatArray, sources: IntArray,
          order: IntArray, lead: FloatArray, pose: FloatArray, after: FloatArray,
          trailer: FloatArray, beta: FloatArray, switches: FloatArray, diverged: FloatArray,
          command: FloatArray, report: FloatArray, held_saturated: FloatArray, k: int, t: float,
          dt: float, control_dt: float, control_every: int, divergence_distance: float,
          lmodel: float, ld: float, leader_out: FloatArray, follower_out: FloatArray, n: int,
          two: float, scalar: bool) -> None:
    """Step ``k`` of lane ``n``: the leader's driver, each follower's control (in ``order``,
    each from its source's broadcast: ``sources`` -1 for the leader's, ``j`` for follower
    ``j``'s posture and command), every car."""
    lx, ly, lth, lph = lead[0], lead[1], lead[2], lead[3]
    wanted_nu, wanted_omega = leader_input(segments, leader_car, lph, t, dt, two, scalar)
    cmd_nu, cmd_omega, cut = saturate(wanted_nu, wanted_omega, lph, leader_car, dt)
    lead_jam = jammed(leader_car, lph, cmd_nu)
    lspeed = 0.0 if lead_jam else front_speed(leader_car, cmd_nu, lph)
    lomega = cmd_omega
    nx, ny, nth, nph, anu, aomega, sat, jam = advance(leader_car, lx, ly, lth, lph, cmd_nu,
                                                      cmd_omega, dt)
    leader_out[0, k, n], leader_out[1, k, n], leader_out[2, k, n] = lx, ly, lth
    leader_out[3, k, n], leader_out[4, k, n], leader_out[5, k, n] = lph, anu, aomega
    leader_out[6, k, n] = 1.0 if (cut or sat) else 0.0
    leader_out[7, k, n] = 1.0 if jam else 0.0
    leader_out[8, k, n] = 1.0 if sat else 0.0
    for i in order:
        spec = rows[k, i] if rows.shape[0] > 0 else followers[i]
        slot = plan[k, i] if plan.shape[0] > 0 else slots[i]
        x, y, th, ph = pose[i, 0], pose[i, 1], pose[i, 2], pose[i, 3]
        j = sources[i]
        if j < 0:
            sx, sy, sth, sph, sspeed, somega, sd, smodel = (lx, ly, lth, lph, lspeed, lomega,
                                                            ld, lmodel)
        else:
            source = rows[k, j] if rows.shape[0] > 0 else followers[j]
            sx, sy, sth, sph = pose[j, 0], pose[j, 1], pose[j, 2], pose[j, 3]
            somega = command[j, 1]
            sspeed = (0.0 if jammed(source, sph, command[j, 0])
                      else front_speed(source, command[j, 0], sph))
            sd, smodel = source[WHEELBASE], source[MODEL]
        if k == 0:
            trailer[i, 0], trailer[i, 1], beta[i] = follower_start(
                spec, slot, sth, sph, sspeed, somega, sd, smodel, th, two, scalar)
        if k % control_every == 0:
            (command[i, 0], command[i, 1], trailer[i, 0], trailer[i, 1], beta[i], switched,
             diverged[i], held_saturated[i], rx, ry, rth, rph, error, heading, guarded,
             blown_up, _, inside, beyond, stalled) = follower_control(
                spec, slot, sx, sy, sth, sph, sspeed, somega, sd, smodel,
                x, y, th, ph, trailer[i, 0], trailer[i, 1], beta[i], diverged[i], control_dt,
                divergence_distance, two, scalar)
            if switched:
                switches[i] += 1.0
            held = report[i]
            held[0], held[1], held[2], held[3] = rx, ry, rth, rph
            held[4], held[5] = error, heading
            held[6] = 1.0 if guarded else 0.0
            held[7] = 1.0 if blown_up else 0.0
            held[8] = 1.0 if inside else 0.0
            held[9] = 1.0 if beyond else 0.0
            held[10] = 1.0 if stalled else 0.0
        px, py, pth, pph, fnu, fomega, fsat, fjam = advance(spec, x, y, th, ph, command[i, 0],
                                                            command[i, 1], dt)
        out = follower_out[i]
        out[0, k, n], out[1, k, n], out[2, k, n], out[3, k, n] = x, y, th, ph
        out[4, k, n], out[5, k, n] = fnu, fomega
        out[6, k, n] = 1.0 if (fsat or held_saturated[i]) else 0.0
        out[7, k, n] = 1.0 if fjam else 0.0
        for c in range(6):
            out[8 + c, k, n] = report[i, c]
        out[14, k, n] = switches[i]
        for c in range(5):
            out[15 + c, k, n] = report[i, 6 + c]
        out[20, k, n] = 1.0 if diverged[i] else 0.0
        out[21, k, n] = 1.0 if fsat else 0.0
        after[i, 0], after[i, 1], after[i, 2], after[i, 3] = px, py, pth, pph
    pose[:, :] = after
    lead[0], lead[1], lead[2], lead[3] = nx, ny, nth, nph


BLOCK = 32
"""Lanes per block in :func:`simulate_many`: a block's samples at one step share cache lines."""


@parallel_kernel
def simulate_many(leader_car: FloatArray, segments: FloatArray, followers: FloatArray,
                  slots: FloatArray, plan: FloatArray, rows: FloatArray,
                  sources: IntArray, order: IntArray,
                  leader0: FloatArray, followers0: FloatArray, dt: float, steps: int,
                  control_every: int,
                  divergence_distance: float, leader_out: FloatArray,
                  follower_out: FloatArray, two: float, scalar: bool) -> None:
    """:func:`simulate_block` over blocks of BLOCK lanes, spread over the cores (the outputs'
    trailing axis is the batch's, so each series is one contiguous (K + 1, B) block, as the
    numpy path returns it)."""
    total = leader0.shape[0]
    blocks = (total + BLOCK - 1) // BLOCK
    for j in prange(blocks):
        lo, hi = j * BLOCK, min(total, (j + 1) * BLOCK)
        simulate_block(leader_car, segments, followers, slots[lo:hi], plan, rows, sources,
                       order, leader0[lo:hi],
                       followers0[lo:hi], dt, steps, control_every, divergence_distance,
                       leader_out[:, :, lo:hi], follower_out[:, :, :, lo:hi], two, scalar)
