"""Write a batch run (:class:`~fwds_kinematics.batch.SimResult`) as a rosbag2 bag.

The bag carries the topics of a live run (DESIGN.md, "Topics"; every name from
:mod:`fwds_kinematics.contract`), so reports, replay and Foxglove treat a batch run and a run
recorded over DDS alike. Format: a rosbag2 directory, version 9, MCAP storage, CDR, no
compression; the scenario's YAML text and name in the metadata's ``custom_data``
(:data:`SCENARIO_KEY`, :data:`SCENARIO_NAME_KEY`). Time is sim time from 0: sample ``k`` at
``t_k`` (s) is logged and stamped at ``round(t_k * 1e9)`` ns.

Per sample: ``/clock``; per robot odometry, joint states and the command answering that
sample; the leader's broadcast posture; one controller status per follower. Every
``status_period`` one car status per robot, every ``marker_period`` the markers.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores.ros2_jazzy import (
    builtin_interfaces__msg__Duration as Duration,
)
from rosbags.typesys.stores.ros2_jazzy import (
    builtin_interfaces__msg__Time as Time,
)
from rosbags.typesys.stores.ros2_jazzy import (
    diagnostic_msgs__msg__DiagnosticArray as DiagnosticArray,
)
from rosbags.typesys.stores.ros2_jazzy import (
    diagnostic_msgs__msg__DiagnosticStatus as DiagnosticStatus,
)
from rosbags.typesys.stores.ros2_jazzy import (
    diagnostic_msgs__msg__KeyValue as KeyValue,
)
from rosbags.typesys.stores.ros2_jazzy import (
    geometry_msgs__msg__Point as Point,
)
from rosbags.typesys.stores.ros2_jazzy import (
    geometry_msgs__msg__Pose as Pose,
)
from rosbags.typesys.stores.ros2_jazzy import (
    geometry_msgs__msg__PoseWithCovariance as PoseWithCovariance,
)
from rosbags.typesys.stores.ros2_jazzy import (
    geometry_msgs__msg__Quaternion as Quaternion,
)
from rosbags.typesys.stores.ros2_jazzy import (
    geometry_msgs__msg__Twist as Twist,
)
from rosbags.typesys.stores.ros2_jazzy import (
    geometry_msgs__msg__TwistWithCovariance as TwistWithCovariance,
)
from rosbags.typesys.stores.ros2_jazzy import (
    geometry_msgs__msg__Vector3 as Vector3,
)
from rosbags.typesys.stores.ros2_jazzy import (
    nav_msgs__msg__Odometry as Odometry,
)
from rosbags.typesys.stores.ros2_jazzy import (
    rosgraph_msgs__msg__Clock as Clock,
)
from rosbags.typesys.stores.ros2_jazzy import (
    sensor_msgs__msg__CompressedImage as CompressedImage,
)
from rosbags.typesys.stores.ros2_jazzy import (
    sensor_msgs__msg__JointState as JointState,
)
from rosbags.typesys.stores.ros2_jazzy import (
    std_msgs__msg__ColorRGBA as ColorRGBA,
)
from rosbags.typesys.stores.ros2_jazzy import (
    std_msgs__msg__Header as Header,
)
from rosbags.typesys.stores.ros2_jazzy import (
    visualization_msgs__msg__Marker as Marker,
)
from rosbags.typesys.stores.ros2_jazzy import (
    visualization_msgs__msg__MarkerArray as MarkerArray,
)
from rosbags.typesys.stores.ros2_jazzy import (
    visualization_msgs__msg__MeshFile as MeshFile,
)

from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.batch import FollowerTrace, Formation, RobotTrace, SimResult
from fwds_kinematics.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    DRIVE_JOINTS,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    POSTURE_JOINTS,
    STEER_JOINT,
    WORLD_FRAME,
    CarKey,
    ControllerKey,
    Mode,
    base_frame,
    car_status_name,
    cmd_drive_topic,
    controller_status_name,
    joint_states_topic,
    odom_topic,
)
from fwds_kinematics.models import MODELS
from fwds_kinematics.state import RobotParams

SCENARIO_KEY = "fwds.scenario"
"""``custom_data`` key of the scenario's YAML text."""
SCENARIO_NAME_KEY = "fwds.scenario_name"
"""``custom_data`` key of the scenario's name."""

_UNSPECIFIED = QosTime(sec=0, nsec=0)  # rmw's "unspecified": the default (infinite) duration
DATA_QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
               _UNSPECIFIED, _UNSPECIFIED, QosLiveliness.AUTOMATIC, _UNSPECIFIED, False)
"""Offered QoS of the data topics: reliable, volatile, keep last 10."""
CLOCK_QOS = Qos(QosHistory.KEEP_LAST, 1, QosReliability.BEST_EFFORT, QosDurability.VOLATILE,
                _UNSPECIFIED, _UNSPECIFIED, QosLiveliness.AUTOMATIC, _UNSPECIFIED, False)
"""Offered QoS of ``/clock``: best effort, keep last 1 (as rclcpp's ClockQoS)."""

TRAIL_LENGTH = 200
"""Front-point positions in a robot's trail marker, one per marker period."""

# Marker ids inside each robot's namespace: stable, so each array replaces the previous one.
_BODY_ID, _WHEEL_ID, _TRAIL_ID, _TARGET_ID = 0, 1, 2, 3
_LEADER_RGB = (0.85, 0.20, 0.18)
_FOLLOWER_RGB = ((0.16, 0.42, 0.85), (0.15, 0.62, 0.30), (0.90, 0.58, 0.10),
                 (0.58, 0.30, 0.78), (0.10, 0.65, 0.70), (0.55, 0.40, 0.25))

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_ZERO_COVARIANCE = np.zeros(36)  # the simulation is exact; shared and never written to
_NO_EFFORT = np.zeros(0)
_NO_BYTES = np.zeros(0, dtype=np.uint8)
_FOREVER = Duration(sec=0, nanosec=0)
_IDENTITY = Pose(position=Point(x=0.0, y=0.0, z=0.0),
                 orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


@dataclass(frozen=True)
class _Car:
    """One robot's per-sample values, converted once to Python scalars and row views so that
    building a message per sample costs no numpy scalar conversions."""

    name: str
    wheelbase: float
    drive_joint: str
    x: list[float]
    y: list[float]
    qz: list[float]
    qw: list[float]
    wheel_heading: list[float]
    body_vx: list[float]
    body_vy: list[float]
    yaw_rate: list[float]
    saturated: list[bool]
    jammed: list[bool]
    jam_events: list[int]
    joint_position: FloatArray
    """Rows ``[phi (rad), wheel angle (rad)]``."""
    joint_velocity: FloatArray
    """Rows ``[omega (rad/s), nu / r (rad/s)]``."""
    cmd_velocity: FloatArray
    """Rows ``[nu / r (rad/s), omega (rad/s)]``."""
    posture_position: FloatArray
    """Rows ``[x, y, theta, phi, wheel angle]``."""
    posture_velocity: FloatArray
    """Rows ``[x', y', theta', omega, nu / r]``."""


@dataclass(frozen=True)
class _Controller:
    """One follower's controller view per sample, as strings and flags ready for its status."""

    name: str
    status_name: str
    values: list[list[tuple[str, str]]]
    level: list[int]
    mode: list[str]
    target_x: list[float]
    target_y: list[float]


def _rows(*columns: FloatArray) -> FloatArray:
    """Stack per-sample columns into C-contiguous rows (one message's array per row)."""
    return np.ascontiguousarray(np.stack(columns, axis=1), dtype=np.float64)


def _car(trace: RobotTrace, robot: RobotParams, time: FloatArray) -> _Car:
    p = trace.posture
    nu, omega = trace.command.nu, trace.command.omega
    # A jammed car does not move (integrate.advance freezes x, y and theta).
    speed = np.where(trace.jammed, 0.0, MODELS[robot.model].front_speed(nu, p.phi))
    psi = p.theta + p.phi
    yaw_rate = speed * np.sin(p.phi) / robot.wheelbase
    wheel_rate = nu / robot.wheel_radius
    # Sample k's command is applied over [t_k, t_k+1): the angle at t_k sums the earlier steps.
    wheel_angle = np.concatenate(([0.0], np.cumsum(wheel_rate[:-1] * np.diff(time))))
    rising = trace.jammed & ~np.concatenate(([False], trace.jammed[:-1]))
    return _Car(
        name=trace.name,
        wheelbase=robot.wheelbase,
        drive_joint=DRIVE_JOINTS[robot.model],
        x=p.x.tolist(),
        y=p.y.tolist(),
        qz=np.sin(0.5 * p.theta).tolist(),
        qw=np.cos(0.5 * p.theta).tolist(),
        wheel_heading=psi.tolist(),
        body_vx=(speed * np.cos(p.phi)).tolist(),
        body_vy=(speed * np.sin(p.phi)).tolist(),
        yaw_rate=yaw_rate.tolist(),
        saturated=trace.saturated.tolist(),
        jammed=trace.jammed.tolist(),
        jam_events=np.cumsum(rising).tolist(),
        joint_position=_rows(p.phi, wheel_angle),
        joint_velocity=_rows(omega, wheel_rate),
        cmd_velocity=_rows(wheel_rate, omega),
        posture_position=_rows(p.x, p.y, p.theta, p.phi, wheel_angle),
        posture_velocity=_rows(speed * np.cos(psi), speed * np.sin(psi), yaw_rate, omega,
                               wheel_rate),
    )


def _flag(value: bool) -> str:
    return "true" if value else "false"


def _controller(trace: FollowerTrace) -> _Controller:
    ref = trace.reference
    warn = trace.car.saturated | trace.guarded | trace.infeasible | trace.blown_up
    diverged: BoolArray = trace.diverged
    level = np.where(diverged, DiagnosticStatus.ERROR,
                     np.where(warn, DiagnosticStatus.WARN, DiagnosticStatus.OK))
    mode = [Mode.STOPPED if d else Mode.TRACKING for d in diverged.tolist()]
    columns: list[tuple[str, list[str]]] = [
        (ControllerKey.POSITION_ERROR, [repr(v) for v in trace.position_error.tolist()]),
        (ControllerKey.HEADING_ERROR, [repr(v) for v in trace.heading_error.tolist()]),
        (ControllerKey.REFERENCE_X, [repr(v) for v in ref.x.tolist()]),
        (ControllerKey.REFERENCE_Y, [repr(v) for v in ref.y.tolist()]),
        (ControllerKey.REFERENCE_THETA, [repr(v) for v in ref.theta.tolist()]),
        (ControllerKey.REFERENCE_PHI, [repr(v) for v in ref.phi.tolist()]),
        (ControllerKey.MODE, mode),
        (ControllerKey.FRAME_SWITCHES,
         [str(v) for v in trace.frame_switches.astype(np.int64).tolist()]),
        (ControllerKey.SATURATED, [_flag(v) for v in trace.car.saturated.tolist()]),
        (ControllerKey.GUARDED, [_flag(v) for v in trace.guarded.tolist()]),
        (ControllerKey.BLOWN_UP, [_flag(v) for v in trace.blown_up.tolist()]),
        (ControllerKey.INFEASIBLE, [_flag(v) for v in trace.infeasible.tolist()]),
        (ControllerKey.DIVERGED, [_flag(v) for v in diverged.tolist()]),
        (ControllerKey.REJECTED, ["0"] * len(mode)),
    ]
    values = [list(zip([key for key, _ in columns], row, strict=True))
              for row in zip(*(column for _, column in columns), strict=True)]
    return _Controller(trace.car.name, controller_status_name(trace.car.name), values,
                       level.tolist(), mode, ref.x.tolist(), ref.y.tolist())


def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _odometry(car: _Car, k: int, world: Header, child_frame: str) -> Odometry:
    pose = Pose(position=Point(x=car.x[k], y=car.y[k], z=0.0),
                orientation=Quaternion(x=0.0, y=0.0, z=car.qz[k], w=car.qw[k]))
    twist = Twist(linear=Vector3(x=car.body_vx[k], y=car.body_vy[k], z=0.0),
                  angular=Vector3(x=0.0, y=0.0, z=car.yaw_rate[k]))
    return Odometry(header=world, child_frame_id=child_frame,
                    pose=PoseWithCovariance(pose=pose, covariance=_ZERO_COVARIANCE),
                    twist=TwistWithCovariance(twist=twist, covariance=_ZERO_COVARIANCE))


def _joints(header: Header, names: list[str], position: FloatArray,
            velocity: FloatArray) -> JointState:
    return JointState(header=header, name=names, position=position, velocity=velocity,
                      effort=_NO_EFFORT)


def _status(level: int, name: str, message: str, hardware_id: str,
            values: list[tuple[str, str]]) -> DiagnosticStatus:
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                            values=[KeyValue(key=key, value=value) for key, value in values])


def _car_status(car: _Car, k: int) -> DiagnosticStatus:
    jammed, saturated = car.jammed[k], car.saturated[k]
    level = DiagnosticStatus.WARN if jammed or saturated else DiagnosticStatus.OK
    message = "jammed" if jammed else "saturated" if saturated else "ok"
    return _status(level, car_status_name(car.name), message, car.name, [
        (CarKey.JAMMED, _flag(jammed)),
        (CarKey.JAM_EVENTS, str(car.jam_events[k])),
        (CarKey.SATURATED, _flag(saturated)),
        (CarKey.REJECTED, "0"),
    ])


def _yaw(angle: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=float(np.sin(0.5 * angle)), w=float(np.cos(0.5 * angle)))


def _marker(header: Header, ns: str, marker_id: int, kind: int, pose: Pose, scale: Vector3,
            color: ColorRGBA, points: list[Point] | None = None) -> Marker:
    return Marker(header=header, ns=ns, id=marker_id, type=kind, action=Marker.ADD, pose=pose,
                  scale=scale, color=color, lifetime=_FOREVER, frame_locked=False,
                  points=points or [], colors=[], texture_resource="",
                  texture=CompressedImage(header=header, format="", data=_NO_BYTES),
                  uv_coordinates=[], text="", mesh_resource="",
                  mesh_file=MeshFile(filename="", data=_NO_BYTES),
                  mesh_use_embedded_materials=False)


class _Artist:
    """One robot's markers: body, front-wheel arrow, trail and (followers) target point.

    Sizes scale with the wheelbase ``d`` (m); the body is a rectangle from the rear axle to the
    front point, 0.3 d wide, with a margin of 0.05 d all round.
    """

    def __init__(self, car: _Car, rgb: tuple[float, float, float]) -> None:
        d = car.wheelbase
        margin, half_width = 0.05 * d, 0.15 * d + 0.05 * d
        self._car = car
        self._outline = [Point(x=x, y=y, z=0.0) for x, y in (
            (margin, half_width), (-d - margin, half_width), (-d - margin, -half_width),
            (margin, -half_width), (margin, half_width))]
        self._line = Vector3(x=0.04 * d, y=0.0, z=0.0)
        self._arrow = Vector3(x=0.5 * d, y=0.06 * d, z=0.12 * d)
        self._sphere = Vector3(x=0.2 * d, y=0.2 * d, z=0.2 * d)
        self._color = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
        self._dark = ColorRGBA(r=0.5 * rgb[0], g=0.5 * rgb[1], b=0.5 * rgb[2], a=1.0)
        self._faint = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=0.5)
        self._trail: deque[Point] = deque(maxlen=TRAIL_LENGTH)

    def markers(self, k: int, header: Header, target: tuple[float, float] | None) -> list[Marker]:
        """The robot's markers at sample ``k``; ``target`` is a follower's reference (m)."""
        car, ns = self._car, self._car.name
        front = Point(x=car.x[k], y=car.y[k], z=0.0)
        self._trail.append(front)
        body = Pose(position=front, orientation=Quaternion(x=0.0, y=0.0, z=car.qz[k],
                                                           w=car.qw[k]))
        wheel = Pose(position=front, orientation=_yaw(car.wheel_heading[k]))
        out = [
            _marker(header, ns, _BODY_ID, Marker.LINE_STRIP, body, self._line, self._color,
                    self._outline),
            _marker(header, ns, _WHEEL_ID, Marker.ARROW, wheel, self._arrow, self._dark),
            _marker(header, ns, _TRAIL_ID, Marker.LINE_STRIP, _IDENTITY, self._line,
                    self._faint, list(self._trail)),
        ]
        if target is not None:
            at = Pose(position=Point(x=target[0], y=target[1], z=0.0),
                      orientation=_IDENTITY.orientation)
            out.append(_marker(header, ns, _TARGET_ID, Marker.SPHERE, at, self._sphere,
                               self._faint))
        return out


def _stride(period: float, dt: float, what: str) -> int:
    if not period > 0.0:
        msg = f"{what} must be positive (s), got {period!r}"
        raise ValueError(msg)
    return max(1, round(period / dt))


def _check(result: SimResult, formation: Formation) -> None:
    if np.ndim(result.leader.posture.x) != 1:
        msg = f"a bag holds one scenario; got a batch of shape {np.shape(result.leader.posture.x)}"
        raise ValueError(msg)
    names = [f.car.name for f in result.followers]
    expected = [f.name for f in formation.followers]
    if result.leader.name != formation.leader.name or names != expected:
        msg = (f"result robots {[result.leader.name, *names]} do not match the formation's "
               f"{[formation.leader.name, *expected]}")
        raise ValueError(msg)


def write_sim_bag(
    result: SimResult,
    formation: Formation,
    scenario_name: str,
    scenario_yaml: str,
    bag_dir: Path,
    *,
    marker_period: float = 0.1,
    status_period: float = 0.1,
) -> None:
    """Write ``result`` (a single scenario of ``formation``) as a bag at ``bag_dir``.

    ``bag_dir`` must not exist. ``marker_period`` and ``status_period`` (s) are rounded to whole
    samples. Messages are written as they are built and the writer is closed even on failure,
    so an interrupted write still leaves a readable bag of what was written. Raises
    ``ValueError`` for a batch result or one that does not belong to ``formation``, and
    ``rosbags.rosbag2.WriterError`` if ``bag_dir`` exists.
    """
    _check(result, formation)
    time = result.time
    dt = float(time[1] - time[0]) if len(time) > 1 else 1.0
    marker_stride = _stride(marker_period, dt, "marker_period")
    status_stride = _stride(status_period, dt, "status_period")
    cars = [_car(result.leader, formation.leader.robot, time)] + [
        _car(f.car, spec.robot, time)
        for f, spec in zip(result.followers, formation.followers, strict=True)]
    controllers = [_controller(f) for f in result.followers]
    rgbs = [_LEADER_RGB, *itertools.islice(itertools.cycle(_FOLLOWER_RGB), len(controllers))]
    artists = [_Artist(car, rgb) for car, rgb in zip(cars, rgbs, strict=True)]
    targets: list[list[tuple[float, float]] | None] = [None] + [
        list(zip(c.target_x, c.target_y, strict=True)) for c in controllers]
    leader = cars[0]
    posture_names = [*POSTURE_JOINTS, STEER_JOINT, leader.drive_joint]

    writer = Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data(SCENARIO_KEY, scenario_yaml)
    writer.set_custom_data(SCENARIO_NAME_KEY, scenario_name)
    writer.open()
    try:
        def connect(topic: str, msgtype: str, qos: Qos = DATA_QOS) -> Connection:
            return writer.add_connection(topic, msgtype, typestore=_TYPESTORE,
                                         offered_qos_profiles=[qos])

        clock = connect(CLOCK_TOPIC, Clock.__msgtype__, CLOCK_QOS)
        per_car = [(connect(odom_topic(c.name), Odometry.__msgtype__),
                    connect(joint_states_topic(c.name), JointState.__msgtype__),
                    connect(cmd_drive_topic(c.name), JointState.__msgtype__),
                    base_frame(c.name), [STEER_JOINT, c.drive_joint],
                    [c.drive_joint, STEER_JOINT]) for c in cars]
        posture = connect(LEADER_POSTURE_TOPIC, JointState.__msgtype__)
        diagnostics = connect(DIAGNOSTICS_TOPIC, DiagnosticArray.__msgtype__)
        markers = connect(MARKERS_TOPIC, MarkerArray.__msgtype__)

        def put(connection: Connection, ns: int, message: object) -> None:
            data = _TYPESTORE.serialize_cdr(message, connection.msgtype)
            writer.write(connection, ns, data)

        for k, ns in enumerate(_nanoseconds(time)):
            stamp = _stamp(ns)
            world, bare = Header(stamp=stamp, frame_id=WORLD_FRAME), Header(stamp=stamp,
                                                                            frame_id="")
            put(clock, ns, Clock(clock=stamp))
            for car, (odom, joints, cmd, child, joint_names, cmd_names) in zip(
                    cars, per_car, strict=True):
                put(odom, ns, _odometry(car, k, world, child))
                put(joints, ns, _joints(bare, joint_names, car.joint_position[k],
                                        car.joint_velocity[k]))
                put(cmd, ns, _joints(bare, cmd_names, _NO_EFFORT, car.cmd_velocity[k]))
            put(posture, ns, _joints(bare, posture_names, leader.posture_position[k],
                                     leader.posture_velocity[k]))
            for c in controllers:
                status = _status(c.level[k], c.status_name, c.mode[k], c.name, c.values[k])
                put(diagnostics, ns, DiagnosticArray(header=bare, status=[status]))
            if k % status_stride == 0:
                put(diagnostics, ns, DiagnosticArray(
                    header=bare, status=[_car_status(car, k) for car in cars]))
            if k % marker_stride == 0:
                shown = [m for artist, target in zip(artists, targets, strict=True)
                         for m in artist.markers(k, world, None if target is None else target[k])]
                # rosbags annotates Jazzy's MarkerArray with the older distributions' Marker.
                put(markers, ns, MarkerArray(markers=shown))  # type: ignore[arg-type]
    finally:
        writer.close()


def _nanoseconds(time: FloatArray) -> Iterator[int]:
    """Sample times (s) as integer nanoseconds, ``round(t * 1e9)``."""
    return iter(np.rint(time * 1e9).astype(np.int64).tolist())
