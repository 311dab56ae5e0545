"""Read a run's bag back into typed time series: the one input of metrics and figures.

Works on any bag with the topic contract (DESIGN.md, "Topics"; names from
:mod:`fwds_kinematics.contract`): one written by :func:`fwds_bringup.sim_bag.write_sim_bag`
or one recorded over DDS. Every series is on its messages' ``header.stamp`` (s), sorted by it,
measured from the run's start: a bag recorded by ``fwds run`` holds ``/fwds/start``, whose stamp
(0 in lockstep, the start's wall time in realtime) is subtracted; a batch bag starts at 0.
The robots are those with an odometry topic; the followers are those with a controller status
on ``/diagnostics``; the leader is the one robot without.
"""

from __future__ import annotations

import math
import struct
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar, cast

import numpy as np
import numpy.typing as npt
import yaml
from rosbags.interfaces import Connection
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.stores.ros2_jazzy import (
    builtin_interfaces__msg__Time as Time,
)
from rosbags.typesys.stores.ros2_jazzy import (
    diagnostic_msgs__msg__DiagnosticArray as DiagnosticArray,
)
from rosbags.typesys.stores.ros2_jazzy import (
    nav_msgs__msg__Odometry as Odometry,
)
from rosbags.typesys.stores.ros2_jazzy import (
    sensor_msgs__msg__JointState as JointState,
)
from rosbags.typesys.stores.ros2_jazzy import (
    std_msgs__msg__Header as Header,
)

from fwds_bringup.sim_bag import SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_kinematics.arrays import BoolArray, FloatArray
from fwds_kinematics.contract import (
    DIAGNOSTICS_TOPIC,
    DRIVE_JOINTS,
    START_TOPIC,
    STEER_JOINT,
    CarKey,
    ControllerKey,
    car_status_name,
    cmd_drive_topic,
    controller_status_name,
    joint_states_topic,
    odom_topic,
)
from fwds_kinematics.errors import FwdsError

IntArray = npt.NDArray[np.int64]
_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_DRIVE_JOINT_NAMES = frozenset(DRIVE_JOINTS.values())
_T = TypeVar("_T")


class BagError(FwdsError):
    """A bag is missing, unreadable, or lacks what a run's analysis needs.

    ``path`` is the bag directory and ``problem`` says what is missing or damaged.
    """

    def __init__(self, path: Path, problem: str) -> None:
        self.path = path
        self.problem = problem
        super().__init__(f"{path}: {problem}")


@dataclass(frozen=True)
class CarSeries:
    """A car's status (``car_status_name``) at its own, sparser stamps ``time`` (s)."""

    time: FloatArray
    jammed: BoolArray
    jam_events: IntArray
    """Cumulative count of jams so far."""
    saturated: BoolArray
    rejected: IntArray
    """Cumulative count of commands the car refused."""


@dataclass(frozen=True)
class RobotSeries:
    """One robot's motion and commands.

    At the odometry stamps ``time`` (s): front point ``x``, ``y`` (m), heading ``theta`` (rad,
    unwrapped from the quaternion's yaw), steering angle ``phi`` (rad, from joint states),
    front-point speed ``speed`` (m/s, signed: negative when driving backwards) and
    ``yaw_rate`` (rad/s). At the command stamps ``cmd_time`` (s): the drive wheel's commanded
    rate ``cmd_wheel_rate`` (rad/s, the wheel radius is not in the bag) and the steering rate
    ``cmd_omega`` (rad/s).
    """

    name: str
    time: FloatArray
    x: FloatArray
    y: FloatArray
    theta: FloatArray
    phi: FloatArray
    speed: FloatArray
    yaw_rate: FloatArray
    cmd_time: FloatArray
    cmd_wheel_rate: FloatArray
    cmd_omega: FloatArray
    car: CarSeries


@dataclass(frozen=True)
class ControllerSeries:
    """A follower controller's status (``controller_status_name``) at its stamps ``time`` (s).

    Errors in m and rad, the reference posture (m, m, rad, rad), the mode string, and the
    flags and counters of :class:`fwds_kinematics.contract.ControllerKey`.
    """

    time: FloatArray
    position_error: FloatArray
    heading_error: FloatArray
    reference_x: FloatArray
    reference_y: FloatArray
    reference_theta: FloatArray
    reference_phi: FloatArray
    mode: tuple[str, ...]
    frame_switches: IntArray
    saturated: BoolArray
    guarded: BoolArray
    blown_up: BoolArray
    infeasible: BoolArray
    diverged: BoolArray
    rejected: IntArray


@dataclass(frozen=True)
class RunData:
    """Everything the analysis reads from one bag."""

    bag: Path
    scenario_name: str
    scenario_yaml: str
    leader: str
    robots: dict[str, RobotSeries]
    """Every robot, the leader included, by name."""
    followers: dict[str, ControllerSeries]
    """Each follower's controller, by name, in the scenario's order."""


def _nanoseconds(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _custom_data(bag_dir: Path) -> tuple[str, str]:
    meta = bag_dir / "metadata.yaml"
    try:
        info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
    except FileNotFoundError:
        raise BagError(bag_dir, "no metadata.yaml: not a rosbag2 bag, or its writer was "
                                "killed before closing it") from None
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(bag_dir, f"unreadable metadata.yaml: {exc}") from exc
    custom = info.get("custom_data") or {}
    missing = [key for key in (SCENARIO_KEY, SCENARIO_NAME_KEY) if key not in custom]
    if missing:
        raise BagError(bag_dir, f"metadata.yaml custom_data lacks {missing} (the scenario)")
    return str(custom[SCENARIO_NAME_KEY]), str(custom[SCENARIO_KEY])


def _scenario_robots(scenario_yaml: str) -> list[str]:
    """The robot names of the scenario text, in its order ([] if it has none)."""
    try:
        robots = yaml.safe_load(scenario_yaml).get("robots")
    except (yaml.YAMLError, AttributeError):
        return []
    return [str(name) for name in robots] if isinstance(robots, dict) else []


def _robot_of(topic: str, make: Callable[[str], str]) -> str | None:
    """The robot whose contract topic ``make(robot)`` is ``topic``, if it is one."""
    robot = topic.strip("/").rpartition("/")[0]
    return robot if robot and make(robot) == topic else None


class _Collector:
    """Per-topic rows of plain values, filled while the bag streams past."""

    def __init__(self, robots: list[str], origin_ns: int) -> None:
        self._origin_ns = origin_ns
        self.odom: dict[str, list[tuple[float, ...]]] = defaultdict(list)
        self.joints: dict[str, list[tuple[float, float]]] = defaultdict(list)
        self.cmd: dict[str, list[tuple[float, float, float]]] = defaultdict(list)
        self.statuses: dict[str, list[tuple[float, dict[str, str]]]] = defaultdict(list)
        self.topic_robot: dict[str, tuple[str, str]] = {}
        for robot in robots:
            self.topic_robot[odom_topic(robot)] = ("odom", robot)
            self.topic_robot[joint_states_topic(robot)] = ("joints", robot)
            self.topic_robot[cmd_drive_topic(robot)] = ("cmd", robot)

    def _seconds(self, stamp: Time) -> float:
        # In integer ns first: a wall-clock stamp as float seconds keeps only ~0.2 us.
        return (_nanoseconds(stamp) - self._origin_ns) / 1e9

    def take(self, topic: str, message: object) -> None:
        if topic == DIAGNOSTICS_TOPIC:
            array = cast(DiagnosticArray, message)
            t = self._seconds(array.header.stamp)
            for status in array.status:
                self.statuses[status.name].append(
                    (t, {kv.key: kv.value for kv in status.values}))
            return
        kind, robot = self.topic_robot[topic]
        if kind == "odom":
            odom = cast(Odometry, message)
            q, v = odom.pose.pose.orientation, odom.twist.twist
            yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
            self.odom[robot].append((self._seconds(odom.header.stamp), odom.pose.pose.position.x,
                                     odom.pose.pose.position.y, yaw, v.linear.x, v.linear.y,
                                     v.angular.z))
            return
        joints = cast(JointState, message)
        t = self._seconds(joints.header.stamp)
        if kind == "joints":
            self.joints[robot].append((t, float(joints.position[joints.name.index(STEER_JOINT)])))
            return
        drive = next((i for i, name in enumerate(joints.name) if name in _DRIVE_JOINT_NAMES), None)
        if drive is None:
            msg = f"no drive joint ({sorted(_DRIVE_JOINT_NAMES)}) among {joints.name}"
            raise ValueError(msg)
        self.cmd[robot].append((t, float(joints.velocity[drive]),
                                float(joints.velocity[joints.name.index(STEER_JOINT)])))


def _columns(rows: list[_T], width: int) -> list[FloatArray]:
    """Rows of floats, sorted by their first column (the stamp), as ``width`` columns."""
    table = np.array(rows, dtype=np.float64).reshape(-1, width)
    table = table[np.argsort(table[:, 0], kind="stable")]
    return [table[:, i] for i in range(width)]


class _Statuses:
    """One status name's key-value rows, parsed column by column."""

    def __init__(self, bag: Path, name: str, rows: list[tuple[float, dict[str, str]]]) -> None:
        self._bag, self._name = bag, name
        self._rows = sorted(rows, key=lambda row: row[0])
        self.time = np.array([t for t, _ in self._rows], dtype=np.float64)

    def _values(self, key: str) -> list[str]:
        try:
            return [values[key] for _, values in self._rows]
        except KeyError:
            raise BagError(self._bag, f"status {self._name!r} lacks key {key!r}") from None

    def _parse(self, key: str, parse: Callable[[str], _T]) -> list[_T]:
        try:
            return [parse(value) for value in self._values(key)]
        except (ValueError, KeyError) as exc:
            raise BagError(self._bag, f"status {self._name!r}: bad {key!r}: {exc}") from None

    def floats(self, key: str) -> FloatArray:
        return np.array(self._parse(key, float), dtype=np.float64)

    def ints(self, key: str) -> IntArray:
        return np.array(self._parse(key, int), dtype=np.int64)

    def flags(self, key: str) -> BoolArray:
        return np.array(self._parse(key, {"true": True, "false": False}.__getitem__),
                        dtype=np.bool_)

    def strings(self, key: str) -> tuple[str, ...]:
        return tuple(self._values(key))


def _controller_series(s: _Statuses) -> ControllerSeries:
    k = ControllerKey
    return ControllerSeries(
        time=s.time, position_error=s.floats(k.POSITION_ERROR),
        heading_error=s.floats(k.HEADING_ERROR), reference_x=s.floats(k.REFERENCE_X),
        reference_y=s.floats(k.REFERENCE_Y), reference_theta=s.floats(k.REFERENCE_THETA),
        reference_phi=s.floats(k.REFERENCE_PHI), mode=s.strings(k.MODE),
        frame_switches=s.ints(k.FRAME_SWITCHES), saturated=s.flags(k.SATURATED),
        guarded=s.flags(k.GUARDED), blown_up=s.flags(k.BLOWN_UP),
        infeasible=s.flags(k.INFEASIBLE), diverged=s.flags(k.DIVERGED), rejected=s.ints(k.REJECTED))


def _car_series(s: _Statuses) -> CarSeries:
    return CarSeries(time=s.time, jammed=s.flags(CarKey.JAMMED),
                     jam_events=s.ints(CarKey.JAM_EVENTS), saturated=s.flags(CarKey.SATURATED),
                     rejected=s.ints(CarKey.REJECTED))


def _robot_series(bag: Path, robot: str, seen: _Collector, car: CarSeries) -> RobotSeries:
    for rows, topic in ((seen.odom[robot], odom_topic(robot)),
                        (seen.joints[robot], joint_states_topic(robot))):
        if not rows:
            raise BagError(bag, f"no messages on {topic}")
    time, x, y, yaw, vx, vy, yaw_rate = _columns(seen.odom[robot], 7)
    joint_time, steer = _columns(seen.joints[robot], 2)
    # Exact where the stamps coincide (np.interp returns the sample itself at a knot).
    phi = np.interp(time, joint_time, steer)
    # linear = V (cos phi, sin phi) in the body frame: V's sign is that of the projection.
    speed = np.hypot(vx, vy) * np.sign(vx * np.cos(phi) + vy * np.sin(phi))
    cmd_time, wheel_rate, omega = _columns(seen.cmd[robot], 3)
    return RobotSeries(robot, time, x, y, np.unwrap(yaw), phi, speed, yaw_rate, cmd_time,
                       wheel_rate, omega, car)


def _empty_car() -> CarSeries:
    return CarSeries(np.zeros(0), np.zeros(0, dtype=np.bool_), np.zeros(0, dtype=np.int64),
                     np.zeros(0, dtype=np.bool_), np.zeros(0, dtype=np.int64))


def read_run(bag_dir: Path) -> RunData:
    """Read the run recorded in the rosbag2 directory ``bag_dir``.

    Raises :class:`BagError` if the bag is missing or damaged, lacks the scenario in its
    metadata, a robot's odometry, joint states or command topic, a leader, or a status key.
    """
    if not bag_dir.is_dir():
        raise BagError(bag_dir, "not a directory (a rosbag2 bag is one)" if bag_dir.exists()
                       else "no such bag directory")
    scenario_name, scenario_yaml = _custom_data(bag_dir)
    try:
        reader = Reader(bag_dir)
        reader.open()
    except (ReaderError, OSError) as exc:
        raise BagError(bag_dir, f"cannot open the bag: {exc}") from exc
    try:
        topics: dict[str, list[Connection]] = defaultdict(list)
        for connection in reader.connections:
            topics[connection.topic].append(connection)
        robots = [robot for topic, conns in topics.items()
                  if conns[0].msgtype == Odometry.__msgtype__
                  and (robot := _robot_of(topic, odom_topic)) is not None]
        if not robots:
            raise BagError(bag_dir, "no robot odometry topic (/<robot>/odom) in the bag")
        # The scenario's order, not the order topics first appeared (which DDS decides).
        order = _scenario_robots(scenario_yaml)
        robots.sort(key=lambda r: order.index(r) if r in order else len(order))
        seen = _Collector(robots, _origin_ns(reader, topics.get(START_TOPIC, []), bag_dir))
        for topic in seen.topic_robot:
            if topic not in topics:
                raise BagError(bag_dir, f"no {topic} topic in the bag")
        wanted = [c for topic in (*seen.topic_robot, DIAGNOSTICS_TOPIC) for c in topics[topic]]
        _stream(reader, wanted, seen, bag_dir)
    finally:
        reader.close()

    followers = {robot: _controller_series(_Statuses(bag_dir, name, seen.statuses[name]))
                 for robot in robots
                 if (name := controller_status_name(robot)) in seen.statuses}
    leaders = [robot for robot in robots if robot not in followers]
    if len(leaders) != 1:
        raise BagError(bag_dir, f"expected one robot without a controller status (the "
                                f"leader), found {leaders}")
    cars = {robot: _car_series(_Statuses(bag_dir, name, seen.statuses[name]))
            if (name := car_status_name(robot)) in seen.statuses else _empty_car()
            for robot in robots}
    return RunData(
        bag=bag_dir,
        scenario_name=scenario_name,
        scenario_yaml=scenario_yaml,
        leader=leaders[0],
        robots={robot: _robot_series(bag_dir, robot, seen, cars[robot]) for robot in robots},
        followers=followers,
    )


def _origin_ns(reader: Reader, start: list[Connection], bag: Path) -> int:
    """The stamp (ns) of the run's ``/fwds/start``, or 0 if the bag has none."""
    if not start:
        return 0  # (no connections would mean every message to reader.messages)
    try:
        for connection, _, raw in reader.messages(connections=start):
            header = cast(Header, _TYPESTORE.deserialize_cdr(raw, connection.msgtype))
            return _nanoseconds(header.stamp)
    except (ReaderError, ValueError, IndexError, struct.error) as exc:
        raise BagError(bag, f"damaged {START_TOPIC} message: {exc!r}") from exc
    return 0


def _stream(reader: Reader, connections: list[Connection], seen: _Collector, bag: Path) -> None:
    """Deserialize the wanted connections' messages into ``seen``."""
    where = "at the start"
    try:
        for connection, timestamp, raw in reader.messages(connections=connections):
            where = f"at {connection.topic} t={timestamp} ns"
            seen.take(connection.topic, _TYPESTORE.deserialize_cdr(raw, connection.msgtype))
    except (ReaderError, ValueError, IndexError, struct.error) as exc:
        raise BagError(bag, f"damaged or unexpected message {where}: {exc!r}") from exc
