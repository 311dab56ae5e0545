"""Library types <-> rclpy messages of the topic contract (README, "Topic contract").

One message-building path for everything that publishes or records: the nodes publish these
messages and the batch bag writer
(:mod:`fwds_bringup.bag.batch_writer`) serializes the same ones, so a
batch bag and a live recording cannot drift apart. Names, frames, joints and keys come from
:mod:`fwds_sim.wire.contract`; units are SI, angles in radians.

Times: a stamp is an integer number of nanoseconds. Sim time ``t_k = k dt`` (s) becomes
``round(t_k * 1e9)`` ns (:func:`nanoseconds`), so every node computes the same stamp for step
``k`` and stamps are compared as integers, never as floats.

Parsers check what a node must not act on and raise :class:`BadMessageError` with a
:class:`RejectReason`: a value that is not finite, a wrong frame, a missing joint, arrays that
do not match the joint names, an orientation that is not a planar unit quaternion, a steering
angle past 90 deg. Stamp checks depend on the node's mode and are the node's (node_support).
"""

from __future__ import annotations

import enum
import itertools
import math
import struct
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from fwds_kinematics.errors import FwdsError
from fwds_kinematics.follower import FollowerMemory, FollowerReport
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from fwds_sim.wire.contract import (
    DRIVE_JOINTS,
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    CarKey,
    ControllerKey,
    DriverKey,
    Mode,
    base_frame,
    car_status_name,
    controller_status_name,
    driver_status_name,
)

NS_PER_S = 1_000_000_000
MAX_STEER_MAGNITUDE = 0.5 * math.pi
"""No steering angle past 90 deg is physical (|phi| = pi/2 is the FWDS car's limit)."""
_QUATERNION_TOLERANCE = 1e-6
_DRIVE_JOINT_NAMES = frozenset(DRIVE_JOINTS.values())
_MODEL_OF_DRIVE_JOINT = {joint: model for model, joint in DRIVE_JOINTS.items()}


class RejectReason(enum.Enum):
    """Why a node refused a message; the value names its diagnostics key (:func:`reason_key`)."""

    NOT_FINITE = "not_finite"
    WRONG_FRAME = "wrong_frame"
    MISSING_JOINT = "missing_joint"
    MALFORMED = "malformed"
    """Array lengths that do not match the joint names, or not a planar unit quaternion."""
    STEER_RANGE = "steer_out_of_range"
    """|phi| > pi/2."""
    WRONG_STAMP = "wrong_stamp"
    """Lockstep: not the stamp of the step the node is waiting for."""
    FUTURE_STAMP = "future_stamp"
    """Realtime: more than the allowed lead ahead of the node's clock."""
    STALE_STAMP = "stale_stamp"
    """Realtime: older than the node's stale (or command) timeout."""


def reason_key(reason: RejectReason) -> str:
    """The diagnostics key counting rejections for ``reason``, e.g. ``rejected.not_finite``."""
    return f"rejected.{reason.value}"


class BadMessageError(FwdsError):
    """A message a node must reject: ``reason`` is counted, ``detail`` says what was wrong."""

    def __init__(self, reason: RejectReason, detail: str) -> None:
        self.reason = reason
        self.detail = detail
        super().__init__(f"{reason.value}: {detail}")


Rejections = Mapping[RejectReason, int]
"""Rejected messages per reason (reasons never seen may be absent)."""


# --- time ---------------------------------------------------------------------------------

def nanoseconds(t: float) -> int:
    """Seconds to the integer nanoseconds of a stamp: ``round(t * 1e9)``."""
    return round(t * 1e9)


def to_time(stamp_ns: int) -> Time:
    """Integer nanoseconds to ``builtin_interfaces/Time``."""
    return Time(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S)


def from_time(stamp: Time) -> int:
    """``builtin_interfaces/Time`` to integer nanoseconds (exact)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def header_stamp_ns(raw: bytes) -> int:
    """The stamp (ns) of a serialized message that starts with a ``std_msgs/Header`` (its CDR
    bytes, as a raw subscription delivers them), read without deserializing the message."""
    endian = "<" if raw[1] == 1 else ">"  # encapsulation kind: 0x0001 CDR_LE, 0x0000 CDR_BE
    sec, nanosec = struct.unpack_from(f"{endian}iI", raw, 4)  # after the 4-byte encapsulation
    return int(sec) * NS_PER_S + int(nanosec)


def _header(stamp_ns: int, frame_id: str = "") -> Header:
    return Header(stamp=to_time(stamp_ns), frame_id=frame_id)


def clock(stamp_ns: int) -> Clock:
    """``/clock`` at ``stamp_ns``."""
    return Clock(clock=to_time(stamp_ns))


def parse_clock(msg: Clock) -> int:
    """The sim time of a ``/clock`` message (ns)."""
    return from_time(msg.clock)


# --- cars -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class CarState:
    """What a car reports at one instant (scalar fields).

    ``command`` is the input it holds (zero-order hold, after limits) and ``jammed`` whether it
    is jammed under it; together they give the front point's velocity. ``wheel_angle`` (rad) is
    the drive wheel's integrated angle.
    """

    posture: Posture
    command: DriveInput
    jammed: bool
    wheel_angle: float


def front_speed(robot: RobotParams, command: DriveInput, phi: float, jammed: bool) -> float:
    """Front-point speed ``V`` (m/s) under ``command`` at steering ``phi``; 0 when jammed (the
    body does not move, eq. (2) with the jam of integrate.advance)."""
    if jammed:
        return 0.0
    return float(MODELS[robot.model].front_speed(command.nu, np.asarray(phi)))


def odometry(name: str, robot: RobotParams, stamp_ns: int, state: CarState) -> Odometry:
    """``/<name>/odom``: pose = front point and yaw; body-frame twist of the front point
    ``(V cos phi, V sin phi)`` and ``theta' = V sin phi / d`` (eq. (4); eq. (2) moved to the
    front point)."""
    p = state.posture
    theta, phi = float(p.theta), float(p.phi)
    speed = front_speed(robot, state.command, phi, state.jammed)
    msg = Odometry(header=_header(stamp_ns, WORLD_FRAME), child_frame_id=base_frame(name))
    pose = msg.pose.pose
    pose.position.x = float(p.x)
    pose.position.y = float(p.y)
    pose.orientation.z = math.sin(0.5 * theta)
    pose.orientation.w = math.cos(0.5 * theta)
    twist = msg.twist.twist
    twist.linear.x = speed * math.cos(phi)
    twist.linear.y = speed * math.sin(phi)
    twist.angular.z = speed * math.sin(phi) / robot.wheelbase
    return msg


def joint_states(robot: RobotParams, stamp_ns: int, state: CarState) -> JointState:
    """``/<robot>/joint_states``: ``front_steer`` (phi, omega) and the drive wheel (angle,
    nu / r)."""
    return JointState(
        header=_header(stamp_ns), name=[STEER_JOINT, DRIVE_JOINTS[robot.model]],
        position=[float(state.posture.phi), state.wheel_angle],
        velocity=[float(state.command.omega), float(state.command.nu) / robot.wheel_radius])


def cmd_drive(robot: RobotParams, stamp_ns: int, command: DriveInput) -> JointState:
    """``/<robot>/cmd_drive``: drive wheel rate ``nu / r`` and steering rate ``omega`` (rad/s),
    stamped with the state time it answers."""
    return JointState(header=_header(stamp_ns), name=[DRIVE_JOINTS[robot.model], STEER_JOINT],
                      velocity=[float(command.nu) / robot.wheel_radius, float(command.omega)])


@dataclass(frozen=True)
class OdomReading:
    """A parsed odometry message: stamp (ns), front point (m), heading ``theta`` (rad, from the
    quaternion, in (-2 pi, 2 pi]) and the body-frame twist (m/s, m/s, rad/s)."""

    stamp_ns: int
    x: float
    y: float
    theta: float
    vx: float
    vy: float
    yaw_rate: float


@dataclass(frozen=True)
class JointReading:
    """Parsed joint states: stamp (ns), steering angle and rate, drive wheel angle and rate."""

    stamp_ns: int
    phi: float
    omega: float
    wheel_angle: float
    wheel_rate: float


def car_posture(odom: OdomReading, joints: JointReading) -> Posture:
    """A car's posture from its odometry and joint states (of the same stamp)."""
    return Posture.of(odom.x, odom.y, odom.theta, joints.phi)


def _require_finite(what: str, values: Sequence[float]) -> None:
    if not all(math.isfinite(v) for v in values):
        raise BadMessageError(RejectReason.NOT_FINITE, f"{what}: {list(values)}")


def _require_steer(phi: float) -> None:
    if abs(phi) > MAX_STEER_MAGNITUDE:
        raise BadMessageError(RejectReason.STEER_RANGE, f"|{STEER_JOINT}| = {abs(phi)!r} > pi/2")


def parse_odometry(msg: Odometry, name: str) -> OdomReading:
    """Check and read ``/<name>/odom``."""
    if msg.header.frame_id != WORLD_FRAME or msg.child_frame_id != base_frame(name):
        raise BadMessageError(RejectReason.WRONG_FRAME,
                              f"frames {msg.header.frame_id!r} -> {msg.child_frame_id!r}, expected "
                              f"{WORLD_FRAME!r} -> {base_frame(name)!r}")
    pose, twist = msg.pose.pose, msg.twist.twist
    q = pose.orientation
    values = (pose.position.x, pose.position.y, q.x, q.y, q.z, q.w, twist.linear.x,
              twist.linear.y, twist.angular.z)
    _require_finite("odometry", values)
    if abs(q.x) + abs(q.y) > _QUATERNION_TOLERANCE or abs(
            math.hypot(q.z, q.w) - 1.0) > _QUATERNION_TOLERANCE:
        raise BadMessageError(RejectReason.MALFORMED,
                              f"orientation ({q.x}, {q.y}, {q.z}, {q.w}) is not a planar unit "
                              "quaternion")
    # 2 atan2(z, w) is exact to 1 ulp of theta (atan2(2wz, 1 - 2z^2) loses one more bit).
    return OdomReading(from_time(msg.header.stamp), pose.position.x, pose.position.y,
                       2.0 * math.atan2(q.z, q.w), twist.linear.x, twist.linear.y,
                       twist.angular.z)


def _joint_values(msg: JointState, wanted: Sequence[str], positions: bool
                  ) -> tuple[list[float], list[float]]:
    """The (positions, velocities) of the ``wanted`` joints, checked."""
    names = list(msg.name)
    missing = [n for n in wanted if n not in names]
    if missing:
        raise BadMessageError(RejectReason.MISSING_JOINT, f"no {missing} among {names}")
    if len(msg.velocity) != len(names) or (positions and len(msg.position) != len(names)):
        raise BadMessageError(RejectReason.MALFORMED,
                              f"{len(names)} names, {len(msg.position)} positions, "
                              f"{len(msg.velocity)} velocities")
    index = [names.index(n) for n in wanted]
    position = [float(msg.position[i]) for i in index] if positions else []
    velocity = [float(msg.velocity[i]) for i in index]
    _require_finite("joint values", position + velocity)
    return position, velocity


def _drive_joint(msg: JointState, model: ModelKind | None) -> str:
    """The drive joint of ``model``, or (``None``) whichever drive joint ``msg`` names."""
    if model is not None:
        return DRIVE_JOINTS[model]
    found = next((str(n) for n in msg.name if n in _DRIVE_JOINT_NAMES), None)
    if found is None:
        raise BadMessageError(RejectReason.MISSING_JOINT,
                              f"no drive joint {sorted(_DRIVE_JOINT_NAMES)} among {list(msg.name)}")
    return found


def parse_joint_states(msg: JointState, model: ModelKind | None) -> JointReading:
    """Check and read ``/<robot>/joint_states`` of a car of ``model`` (``None``: either)."""
    (phi, wheel_angle), (omega, wheel_rate) = _joint_values(
        msg, (STEER_JOINT, _drive_joint(msg, model)), positions=True)
    _require_steer(phi)
    return JointReading(from_time(msg.header.stamp), phi, omega, wheel_angle, wheel_rate)


@dataclass(frozen=True)
class CommandReading:
    """A parsed drive command: the stamp (ns) of the state it answers, and the input."""

    stamp_ns: int
    command: DriveInput


def parse_cmd_drive(msg: JointState, robot: RobotParams) -> CommandReading:
    """Check and read ``/<robot>/cmd_drive``: ``nu = wheel rate * r``."""
    _, (wheel_rate, omega) = _joint_values(msg, (DRIVE_JOINTS[robot.model], STEER_JOINT),
                                           positions=False)
    return CommandReading(from_time(msg.header.stamp),
                          DriveInput.of(wheel_rate * robot.wheel_radius, omega))


# --- the leader's posture ---------------------------------------------------------------------

def leader_posture(robot: RobotParams, stamp_ns: int, motion: LeaderMotion, command: DriveInput,
                   wheel_angle: float) -> JointState:
    """``/formation/leader_posture``: positions ``(x, y, theta, phi, wheel angle)``, velocities
    ``(V cos psi, V sin psi, theta', omega, nu / r)`` with ``psi = theta + phi`` and ``V`` the
    front point's speed under the applied ``command`` (0 when jammed)."""
    p = motion.posture
    x, y, theta, phi = float(p.x), float(p.y), float(p.theta), float(p.phi)
    speed, psi = float(motion.speed), theta + phi
    return JointState(
        header=_header(stamp_ns), name=[*POSTURE_JOINTS, STEER_JOINT, DRIVE_JOINTS[robot.model]],
        position=[x, y, theta, phi, wheel_angle],
        velocity=[speed * math.cos(psi), speed * math.sin(psi),
                  speed * math.sin(phi) / robot.wheelbase, float(motion.omega),
                  float(command.nu) / robot.wheel_radius])


@dataclass(frozen=True)
class PostureReading:
    """A parsed leader posture: stamp (ns), what followers know of the leader, and its drive
    wheel's angle (rad) and rate (rad/s)."""

    stamp_ns: int
    motion: LeaderMotion
    wheel_angle: float
    wheel_rate: float


def parse_leader_posture(msg: JointState, wheelbase: float) -> PostureReading:
    """Check and read the leader's posture; ``wheelbase`` (m) is the leader's.

    The front-point speed is the path velocity projected on ``psi = theta + phi`` (signed, and
    0 for a jammed leader), exact to rounding.
    """
    drive_joint = _drive_joint(msg, None)
    position, velocity = _joint_values(
        msg, (*POSTURE_JOINTS, STEER_JOINT, drive_joint), positions=True)
    x, y, theta, phi, wheel_angle = position
    vx, vy, _, omega, wheel_rate = velocity
    _require_steer(phi)
    psi = theta + phi
    speed = vx * math.cos(psi) + vy * math.sin(psi)
    motion = LeaderMotion(Posture.of(x, y, theta, phi), np.asarray(speed, dtype=np.float64),
                          np.asarray(omega, dtype=np.float64), wheelbase,
                          _MODEL_OF_DRIVE_JOINT[drive_joint])
    return PostureReading(from_time(msg.header.stamp), motion, wheel_angle, wheel_rate)


# --- diagnostics ------------------------------------------------------------------------------

def _flag(value: bool) -> str:
    return "true" if value else "false"


def _parse_flag(value: str) -> bool:
    if value not in ("true", "false"):
        raise BadMessageError(RejectReason.MALFORMED, f"flag {value!r} is neither true nor false")
    return value == "true"


def _rejection_values(total_key: str, rejected: Rejections) -> list[tuple[str, str]]:
    """The total, then one key per reason seen (absent reasons have no key, so a clean run's
    status has exactly the contract's keys)."""
    return [(total_key, str(sum(rejected.values())))] + [
        (reason_key(r), str(n)) for r in RejectReason if (n := rejected.get(r, 0))]


def _parse_rejections(values: Mapping[str, str]) -> dict[RejectReason, int]:
    return {r: int(values[reason_key(r)]) for r in RejectReason if reason_key(r) in values}


def _status(level: bytes, name: str, message: str, hardware_id: str,
            values: Sequence[tuple[str, str]]) -> DiagnosticStatus:
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=v) for k, v in values])


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _lookup(values: Mapping[str, str], key: str) -> str:
    try:
        return values[key]
    except KeyError:
        raise BadMessageError(RejectReason.MALFORMED, f"status lacks key {key!r}") from None


def diagnostic_array(stamp_ns: int, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """One ``/diagnostics`` message."""
    return DiagnosticArray(header=_header(stamp_ns), status=list(statuses))


@dataclass(frozen=True)
class ControllerStatus:
    """A follower controller's status (``fwds/<robot>/controller``), one control sample.

    Errors in m and rad (heading error wrapped), the reference posture, the follower's own
    posture the sample answers (``state``; the driver's markers show it), the mode
    (:class:`fwds_sim.wire.contract.Mode`), the frame switches so far, whether a limit cut the
    command (in the controller or, with the same limits and step, in the car), the law's
    guard, blow-up and infeasibility flags, the latched divergence, and the rejected inputs.
    """

    robot: str
    position_error: float
    heading_error: float
    reference: Posture
    state: Posture
    mode: str
    frame_switches: int
    saturated: bool
    guarded: bool
    blown_up: bool
    infeasible: bool
    diverged: bool
    rejected: Rejections = field(default_factory=dict)

    @staticmethod
    def of(robot: str, report: FollowerReport, memory: FollowerMemory, state: Posture,
           mode: str, saturated: bool, rejected: Rejections) -> ControllerStatus:
        """From one :func:`fwds_kinematics.follower.control` step (scalar fields) answering
        the follower's ``state``."""
        return ControllerStatus(
            robot, float(report.position_error), float(report.heading_error), report.reference,
            state, mode, int(memory.frame_switches), saturated, bool(report.guarded),
            bool(report.blown_up), bool(report.infeasible), bool(memory.diverged),
            dict(rejected))


def controller_status(status: ControllerStatus) -> DiagnosticStatus:
    """ERROR once diverged; WARN while a limit, guard, blow-up or infeasible target shows, or
    the mode is not tracking; OK otherwise. The message is the mode."""
    ref, state = status.reference, status.state
    warn = (status.saturated or status.guarded or status.infeasible or status.blown_up
            or status.mode != Mode.TRACKING)
    level = (DiagnosticStatus.ERROR if status.diverged
             else DiagnosticStatus.WARN if warn else DiagnosticStatus.OK)
    k = ControllerKey
    values = [
        (k.POSITION_ERROR, repr(status.position_error)),
        (k.HEADING_ERROR, repr(status.heading_error)),
        (k.REFERENCE_X, repr(float(ref.x))),
        (k.REFERENCE_Y, repr(float(ref.y))),
        (k.REFERENCE_THETA, repr(float(ref.theta))),
        (k.REFERENCE_PHI, repr(float(ref.phi))),
        (k.STATE_X, repr(float(state.x))),
        (k.STATE_Y, repr(float(state.y))),
        (k.STATE_THETA, repr(float(state.theta))),
        (k.STATE_PHI, repr(float(state.phi))),
        (k.MODE, status.mode),
        (k.FRAME_SWITCHES, str(status.frame_switches)),
        (k.SATURATED, _flag(status.saturated)),
        (k.GUARDED, _flag(status.guarded)),
        (k.BLOWN_UP, _flag(status.blown_up)),
        (k.INFEASIBLE, _flag(status.infeasible)),
        (k.DIVERGED, _flag(status.diverged)),
        *_rejection_values(k.REJECTED, status.rejected),
    ]
    return _status(level, controller_status_name(status.robot), status.mode, status.robot,
                   values)


def parse_controller_status(status: DiagnosticStatus) -> ControllerStatus:
    """Read a controller status back (raises :class:`BadMessageError` on a missing or bad value)."""
    values, k = _values(status), ControllerKey
    try:
        ref, state = (Posture.of(*(float(_lookup(values, key)) for key in keys)) for keys in (
            (k.REFERENCE_X, k.REFERENCE_Y, k.REFERENCE_THETA, k.REFERENCE_PHI),
            (k.STATE_X, k.STATE_Y, k.STATE_THETA, k.STATE_PHI)))
        return ControllerStatus(
            status.hardware_id, float(_lookup(values, k.POSITION_ERROR)),
            float(_lookup(values, k.HEADING_ERROR)), ref, state, _lookup(values, k.MODE),
            int(_lookup(values, k.FRAME_SWITCHES)), _parse_flag(_lookup(values, k.SATURATED)),
            _parse_flag(_lookup(values, k.GUARDED)), _parse_flag(_lookup(values, k.BLOWN_UP)),
            _parse_flag(_lookup(values, k.INFEASIBLE)), _parse_flag(_lookup(values, k.DIVERGED)),
            _parse_rejections(values))
    except ValueError as error:
        raise BadMessageError(RejectReason.MALFORMED, str(error)) from None


@dataclass(frozen=True)
class CarStatus:
    """A simulated car's status (``fwds/<robot>/car``): jammed now, jams so far (rising
    edges), whether a limit cut its last command, whether it stopped because its command is
    older than its timeout (realtime), and the commands it rejected."""

    robot: str
    jammed: bool
    jam_events: int
    saturated: bool
    timed_out: bool = False
    rejected: Rejections = field(default_factory=dict)


def car_status(status: CarStatus) -> DiagnosticStatus:
    """WARN when timed out, jammed or saturated (the message says which), OK otherwise."""
    message = ("command timeout: stopped" if status.timed_out else "jammed" if status.jammed
               else "saturated" if status.saturated else "ok")
    level = DiagnosticStatus.OK if message == "ok" else DiagnosticStatus.WARN
    return _status(level, car_status_name(status.robot), message, status.robot, [
        (CarKey.JAMMED, _flag(status.jammed)),
        (CarKey.JAM_EVENTS, str(status.jam_events)),
        (CarKey.SATURATED, _flag(status.saturated)),
        *_rejection_values(CarKey.REJECTED, status.rejected),
    ])


def parse_car_status(status: DiagnosticStatus) -> CarStatus:
    """Read a car status back."""
    values = _values(status)
    try:
        return CarStatus(status.hardware_id, _parse_flag(_lookup(values, CarKey.JAMMED)),
                         int(_lookup(values, CarKey.JAM_EVENTS)),
                         _parse_flag(_lookup(values, CarKey.SATURATED)),
                         status.message.startswith("command timeout"),
                         _parse_rejections(values))
    except ValueError as error:
        raise BadMessageError(RejectReason.MALFORMED, str(error)) from None


@dataclass(frozen=True)
class DriverStatus:
    """The leader driver's status (``fwds/<leader>/driver``): whether a limit cut its last
    command, whether the leader is jammed, and the inputs it rejected."""

    robot: str
    saturated: bool
    jammed: bool
    rejected: Rejections = field(default_factory=dict)


def driver_status(status: DriverStatus) -> DiagnosticStatus:
    """WARN when jammed or saturated, OK otherwise."""
    message = "jammed" if status.jammed else "saturated" if status.saturated else "ok"
    level = DiagnosticStatus.OK if message == "ok" else DiagnosticStatus.WARN
    return _status(level, driver_status_name(status.robot), message, status.robot, [
        (DriverKey.SATURATED, _flag(status.saturated)),
        (DriverKey.JAMMED, _flag(status.jammed)),
        *_rejection_values(DriverKey.REJECTED, status.rejected),
    ])


# --- markers ------------------------------------------------------------------------------------

TRAIL_LENGTH = 200
"""Front-point positions in a robot's trail marker, one per marker period."""

Rgb = tuple[float, float, float]
LEADER_RGB: Rgb = (0.85, 0.20, 0.18)
FOLLOWER_RGB: tuple[Rgb, ...] = ((0.16, 0.42, 0.85), (0.15, 0.62, 0.30), (0.90, 0.58, 0.10),
                                 (0.58, 0.30, 0.78), (0.10, 0.65, 0.70), (0.55, 0.40, 0.25))

# Marker ids inside each robot's namespace: stable, so each array replaces the previous one.
BODY_ID, WHEEL_ID, TRAIL_ID, TARGET_ID = 0, 1, 2, 3


def robot_colours(followers: int) -> list[Rgb]:
    """The leader's colour, then one per follower (the palette repeats)."""
    return [LEADER_RGB, *itertools.islice(itertools.cycle(FOLLOWER_RGB), followers)]


def _yaw(angle: float) -> Quaternion:
    return Quaternion(z=math.sin(0.5 * angle), w=math.cos(0.5 * angle))


def _colour(rgb: Rgb, scale: float = 1.0, alpha: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=scale * rgb[0], g=scale * rgb[1], b=scale * rgb[2], a=alpha)


class Artist:
    """One robot's markers: body outline, front-wheel arrow, trail and (followers) target.

    Sizes scale with the wheelbase ``d`` (m): the body is a rectangle from the rear axle to the
    front point, 0.3 d wide, with a margin of 0.05 d all round. The trail keeps the front point
    of the last :data:`TRAIL_LENGTH` calls of :meth:`markers`.
    """

    def __init__(self, name: str, wheelbase: float, rgb: Rgb) -> None:
        d = wheelbase
        margin, half_width = 0.05 * d, 0.15 * d + 0.05 * d
        self._name = name
        self._outline = [Point(x=x, y=y) for x, y in (
            (margin, half_width), (-d - margin, half_width), (-d - margin, -half_width),
            (margin, -half_width), (margin, half_width))]
        self._line = Vector3(x=0.04 * d)
        self._arrow = Vector3(x=0.5 * d, y=0.06 * d, z=0.12 * d)
        self._sphere = Vector3(x=0.2 * d, y=0.2 * d, z=0.2 * d)
        self._colour, self._dark = _colour(rgb), _colour(rgb, scale=0.5)
        self._faint = _colour(rgb, alpha=0.5)
        self._trail: deque[Point] = deque(maxlen=TRAIL_LENGTH)

    def _marker(self, header: Header, marker_id: int, kind: int, pose: Pose, scale: Vector3,
                colour: ColorRGBA, points: list[Point] | None = None) -> Marker:
        return Marker(header=header, ns=self._name, id=marker_id, type=kind, action=Marker.ADD,
                      pose=pose, scale=scale, color=colour, points=points or [])

    def markers(self, stamp_ns: int, posture: Posture,
                target: tuple[float, float] | None) -> list[Marker]:
        """The markers at ``posture``; ``target`` is a follower's reference point (m)."""
        header = _header(stamp_ns, WORLD_FRAME)
        theta, phi = float(posture.theta), float(posture.phi)
        front = Point(x=float(posture.x), y=float(posture.y))
        self._trail.append(front)
        out = [
            self._marker(header, BODY_ID, Marker.LINE_STRIP,
                         Pose(position=front, orientation=_yaw(theta)), self._line, self._colour,
                         self._outline),
            self._marker(header, WHEEL_ID, Marker.ARROW,
                         Pose(position=front, orientation=_yaw(theta + phi)), self._arrow,
                         self._dark),
            self._marker(header, TRAIL_ID, Marker.LINE_STRIP, Pose(), self._line, self._faint,
                         list(self._trail)),
        ]
        if target is not None:
            at = Pose(position=Point(x=target[0], y=target[1]))
            out.append(self._marker(header, TARGET_ID, Marker.SPHERE, at, self._sphere,
                                    self._faint))
        return out


def marker_array(markers: Sequence[Marker]) -> MarkerArray:
    """``/formation/markers``."""
    return MarkerArray(markers=list(markers))

