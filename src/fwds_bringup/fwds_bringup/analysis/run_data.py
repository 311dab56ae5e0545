"""Read a run's bag back into typed time series: the one input of metrics and figures.

Works on any bag with the topic contract (docs/dds_stack.md, "Topics"; names from
:mod:`fwds_sim.wire.contract`): one written by :func:`fwds_bringup.bag.batch_writer.write_sim_bag`
or one recorded over DDS, as a rosbag2 directory or a bare ``.mcap`` file. Every series is on
its messages' ``header.stamp`` (s), sorted by it, measured from the run's start: a bag recorded
by ``fwds run`` holds ``/fwds/start``, whose stamp (0 in lockstep, the start's wall time in
realtime) is subtracted; a batch bag starts at 0. The robots are those with an odometry topic;
the followers are those with a controller state topic; the leader is the one robot without.

A bag cut short (its writer killed: an MCAP file without its footer and summary, and often no
``metadata.yaml``) is read up to its last complete record (:mod:`fwds_bringup.bag.stream`);
:attr:`RunData.truncation` says where the file ends, and every series
stops at the last stamp all of them reach, so the run is analysed as if it had ended there.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import yaml

from fwds_bringup.analysis.series import (
    CarSeries,
    ControllerSeries,
    LinkSeries,
    RobotSeries,
    RunData,
)
from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.format import DECODE_ERRORS, TYPESTORE, diagnostics
from fwds_bringup.bag.keys import SCENARIO_KEY, SCENARIO_NAME_KEY, publisher_notes
from fwds_bringup.bag.mcap_scan import Truncation
from fwds_bringup.bag.metadata import BagMetadata
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.bag.stream import stream_bag
from fwds_bringup.scenario.scenario import parse_scenario
from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.state import RobotParams
from fwds_sim.wire import cdr
from fwds_sim.wire.cmd_drive import cmd_drive_columns, parse_cmd_drive
from fwds_sim.wire.contract import (
    DIAGNOSTIC_ARRAY_TYPE,
    DIAGNOSTICS_TOPIC,
    DRIVE_JOINTS,
    HEADER_TYPE,
    JOINT_STATE_TYPE,
    LEADER_POSTURE_TOPIC,
    ODOMETRY_TYPE,
    START_TOPIC,
    STEER_JOINT,
    ControllerKey,
    car_status_name,
    cmd_drive_topic,
    controller_state_topic,
    delivered_command_topic,
    delivered_posture_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.controller_state import StateColumns, read_state_columns
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.joint_states import joint_states_columns
from fwds_sim.wire.joints import DRIVE_JOINT_NAMES
from fwds_sim.wire.leader_posture import parse_leader_posture
from fwds_sim.wire.odometry import odometry_columns, yaw_of
from fwds_sim.wire.status import CarStatus, StatusFields, parse_car_status
from fwds_sim.wire.time import NS_PER_S, from_time, header_stamp_ns


def _scenario_keys(bag: Path, metadata: BagMetadata) -> tuple[str, str]:
    """The scenario's name and text from a bag's metadata (``custom_data``)."""
    custom = metadata.custom_data
    missing = [key for key in (SCENARIO_KEY, SCENARIO_NAME_KEY) if key not in custom]
    if missing:
        raise BagError(bag, f"metadata.yaml custom_data lacks {missing} (the scenario)")
    return custom[SCENARIO_NAME_KEY], custom[SCENARIO_KEY]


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


def _kind(topic: str, msgtype: str) -> tuple[str, str] | None:
    """What the analysis reads from a topic of this type: ``(kind, robot)``, or None."""
    if topic == DIAGNOSTICS_TOPIC and msgtype == DIAGNOSTIC_ARRAY_TYPE:
        return "diagnostics", ""
    if topic == START_TOPIC and msgtype == HEADER_TYPE:
        return "start", ""
    if msgtype == ODOMETRY_TYPE and (robot := _robot_of(topic, odom_topic)):
        return "odom", robot
    if msgtype == JOINT_STATE_TYPE:
        if topic == LEADER_POSTURE_TOPIC:
            return "sent", ""
        if robot := _robot_of(topic, joint_states_topic):
            return "joints", robot
        if robot := _robot_of(topic, cmd_drive_topic):
            return "cmd", robot
        if robot := _robot_of(topic, delivered_posture_topic):
            return "delivered", robot
        if robot := _robot_of(topic, delivered_command_topic):
            return "delivered_cmd", robot
        if robot := _robot_of(topic, controller_state_topic):
            return "state", robot
    return None


_WIDTH = {"odom": 6, "joints": 2, "cmd": 2}
"""Values per message of each fixed-layout kind: odometry ``(x, y, yaw, v_x, v_y, yaw rate)``,
joint states ``(phi, held wheel rate)``, command ``(wheel rate, omega)``."""


@dataclass(frozen=True)
class _Rows:
    """One topic's messages in the bag's order: stamps (ns, not yet from the run's start),
    values of shape (n, width), log times (ns) and positions in the bag's message order."""

    stamps: IntArray
    values: FloatArray
    log: IntArray
    order: IntArray

    def __len__(self) -> int:
        return len(self.stamps)

    def clipped(self, horizon_ns: int) -> _Rows:
        keep = self.stamps <= horizon_ns
        return _Rows(self.stamps[keep], self.values[keep], self.log[keep], self.order[keep])


def _layout_of(kind: str, message: Any) -> tuple[cdr.Layout, tuple[str, ...]] | None:
    """The fixed layout of a topic whose first message is ``message``, and its joint names;
    None for a message that no layout describes (it goes the per-message way)."""
    try:
        if kind == "odom":
            return cdr.odometry_layout(message.header.frame_id, message.child_frame_id), ()
        names = tuple(message.name)
        return cdr.joint_state_layout(message.header.frame_id, names, len(message.position),
                                      len(message.velocity), len(message.effort)), names
    except (AttributeError, TypeError, UnicodeError):
        return None


def _extracted(kind: str, names: tuple[str, ...],
               recs: cdr.Records) -> tuple[IntArray, FloatArray]:
    """The stamps (ns) and values (:data:`_WIDTH`) of decoded records, as :meth:`_Collector.
    _values` gives them one message at a time; ``ValueError`` or ``IndexError`` where it
    would raise."""
    if kind == "odom":
        return odometry_columns(recs)
    if kind == "joints":
        return joint_states_columns(names, recs)
    return cmd_drive_columns(names, recs)


def state_fields(raw: bytes) -> tuple[int, list[str], list[float]]:
    """A controller state of another layout (another tool's, or an older recording's),
    through rosbags: its stamp (ns), joint names and positions."""
    try:
        message = cast(Any, TYPESTORE.deserialize_cdr(raw, JOINT_STATE_TYPE))
    except DECODE_ERRORS as exc:
        raise BadMessageError(RejectReason.MALFORMED, repr(exc)) from exc
    return (from_time(message.header.stamp), list(message.name), message.position.tolist())


class _Collector:
    """What the analysis reads, filled while the bag streams past: the statuses and start at
    once, the fixed-layout topics kept raw and decoded a whole topic at a time
    (:mod:`fwds_sim.wire.cdr`) by :meth:`finish`, each message whose layout differs from its
    topic's first through rosbags' per-message decoder."""

    def __init__(self, bag: Path) -> None:
        self._bag = bag
        self.kinds: dict[str, tuple[str, str] | None] = {}
        """Every topic seen, with what it is to the analysis."""
        self.start_ns: int | None = None
        self._raw: dict[str, tuple[str, list[int], list[int], list[bytes]]] = {}
        """Topic -> (type, bag order, log times, payloads) of the odometry, joint states and
        commands, until :meth:`finish`."""
        self._taken = 0
        self.rows: dict[tuple[str, str], _Rows] = {}
        """(kind, robot) -> that topic's rows, after :meth:`finish`."""
        self.statuses: dict[str, list[tuple[int, StatusFields]]] = defaultdict(list)
        """Status name -> (stamp, fields) of every status on ``/diagnostics``."""
        self._state_payloads: dict[str, list[bytes]] = defaultdict(list)
        """Follower -> its controller states, raw until :meth:`finish`."""
        self.states: dict[str, StateColumns] = {}
        """Follower -> its controller states, after :meth:`finish`."""
        self.command_delays: list[tuple[int, int]] = []
        """(stamp, log time - stamp) of every command (ns), in the bag's order."""
        self.sent: list[int] = []
        """The stamp (ns) of every leader posture sent."""
        self.delivered: dict[str, list[tuple[int, int, bool]]] = defaultdict(list)
        """Follower -> (log time, stamp, valid) of every posture copy its link delivered."""
        self.delivered_commands: dict[str, list[tuple[int, int, bool]]] = defaultdict(list)
        """Follower -> (log time, stamp, valid) of every command copy its link delivered."""

    def wants(self, topic: str, msgtype: str) -> bool:
        """Whether the analysis reads this topic (remembering every topic seen)."""
        if topic not in self.kinds:
            self.kinds[topic] = _kind(topic, msgtype)
        return self.kinds[topic] is not None

    def take(self, topic: str, msgtype: str, log_ns: int, raw: bytes) -> None:
        """Keep one message of a wanted topic: a fixed-layout one raw, the others decoded."""
        kind, robot = cast(tuple[str, str], self.kinds[topic])
        if kind in _WIDTH:
            _, order, log, payloads = self._raw.setdefault(topic, (msgtype, [], [], []))
            order.append(self._taken)
            log.append(log_ns)
            payloads.append(raw)
            self._taken += 1
            return
        if kind == "state":
            self._state_payloads[robot].append(raw)
            return
        if kind == "sent":
            self.sent.append(header_stamp_ns(raw))
            return
        if kind == "delivered":
            self.delivered[robot].append((log_ns, header_stamp_ns(raw), _takeable(raw)))
            return
        if kind == "delivered_cmd":
            self.delivered_commands[robot].append((log_ns, header_stamp_ns(raw),
                                                   _command_takeable(raw)))
            return
        if kind == "diagnostics":
            try:
                self.take_statuses(*diagnostics(raw))
            except BadMessageError as error:
                raise BagError(self._bag, f"damaged or unexpected message at {topic} "
                                          f"t={log_ns} ns: {error.detail}") from None
        elif self.start_ns is None:
            self.start_ns = from_time(cast(Any, self._decoded(topic, msgtype, log_ns, raw)).stamp)

    def take_statuses(self, stamp_ns: int, statuses: Sequence[StatusFields]) -> None:
        """Keep one ``/diagnostics`` message's statuses, stamped ``stamp_ns``."""
        for status in statuses:
            self.statuses[status.name].append((stamp_ns, status))

    def _decoded(self, topic: str, msgtype: str, log_ns: int, raw: bytes) -> object:
        try:
            return TYPESTORE.deserialize_cdr(raw, msgtype)
        except DECODE_ERRORS as exc:
            raise BagError(self._bag, f"damaged or unexpected message at {topic} "
                                      f"t={log_ns} ns: {exc!r}") from exc

    def _values(self, topic: str, msgtype: str, log_ns: int,
                raw: bytes) -> tuple[int, tuple[float, ...]]:
        """One message's stamp (ns) and values (:data:`_WIDTH`), through rosbags."""
        kind, _ = cast(tuple[str, str], self.kinds[topic])
        message = cast(Any, self._decoded(topic, msgtype, log_ns, raw))
        try:
            if kind == "odom":
                v = message.twist.twist
                return from_time(message.header.stamp), (
                    message.pose.pose.position.x, message.pose.pose.position.y,
                    yaw_of(message.pose.pose.orientation), v.linear.x, v.linear.y,
                    v.angular.z)
            t = from_time(message.header.stamp)
            steer = message.name.index(STEER_JOINT)
            drive = next((i for i, name in enumerate(message.name)
                          if name in DRIVE_JOINT_NAMES), None)
            if kind == "joints":
                held = math.nan if drive is None else float(message.velocity[drive])
                return t, (float(message.position[steer]), held)
            if drive is None:
                msg = f"no drive joint ({sorted(DRIVE_JOINT_NAMES)}) among {message.name}"
                raise ValueError(msg)
            return t, (float(message.velocity[drive]), float(message.velocity[steer]))
        except (ValueError, IndexError) as exc:
            raise BagError(self._bag, f"damaged or unexpected message at {topic} "
                                      f"t={log_ns} ns: {exc!r}") from exc

    def finish(self) -> None:
        """Decode every fixed-layout topic kept raw into :attr:`rows` (once streamed)."""
        delays: list[tuple[IntArray, IntArray, IntArray]] = []
        for topic, (msgtype, order, log, payloads) in self._raw.items():
            kind, robot = cast(tuple[str, str], self.kinds[topic])
            rows = self._decode(topic, msgtype, kind, log, payloads)
            self.rows[kind, robot] = _Rows(*rows, np.array(log, dtype=np.int64),
                                           np.array(order, dtype=np.int64))
            if kind == "cmd":
                done = self.rows[kind, robot]
                delays.append((done.order, done.stamps, done.log - done.stamps))
        self._raw.clear()
        for robot, payloads in self._state_payloads.items():
            try:
                self.states[robot] = read_state_columns(payloads, state_fields)
            except BadMessageError as error:
                raise BagError(self._bag, f"{controller_state_topic(robot)}: "
                                          f"{error.detail}") from None
        self._state_payloads.clear()
        if delays:
            bag_order, stamps, delay = (np.concatenate(parts)
                                        for parts in zip(*delays, strict=True))
            by_bag = np.argsort(bag_order, kind="stable")
            self.command_delays = list(zip(stamps[by_bag].tolist(), delay[by_bag].tolist(),
                                           strict=True))

    def _decode(self, topic: str, msgtype: str, kind: str, log: list[int],
                payloads: list[bytes]) -> tuple[IntArray, FloatArray]:
        count = len(payloads)
        stamps = np.zeros(count, dtype=np.int64)
        values = np.zeros((count, _WIDTH[kind]), dtype=np.float64)
        matched = np.zeros(count, dtype=np.bool_)
        try:
            layout = _layout_of(kind, TYPESTORE.deserialize_cdr(payloads[0], msgtype))
        except DECODE_ERRORS:
            layout = None  # the per-message path below says what is wrong
        if layout is not None:
            recs, matched = cdr.unpack(layout[0], payloads)
            try:
                stamps[matched], values[matched] = _extracted(kind, layout[1], recs)
            except (ValueError, IndexError):
                matched[:] = False  # the per-message path says what is wrong, and where
        for i in np.flatnonzero(~matched).tolist():
            stamps[i], values[i] = self._values(topic, msgtype, log[i], payloads[i])
        return stamps, values

    def rows_of(self, kind: str, robot: str) -> _Rows:
        """A robot's rows of ``kind`` (none if it has no messages)."""
        empty = np.zeros(0, dtype=np.int64)
        return self.rows.get((kind, robot), _Rows(empty, np.zeros((0, _WIDTH[kind])), empty,
                                                  empty))

    def robots_with(self, kind: str) -> list[str]:
        """The robots with a topic of ``kind`` (``odom``, ``joints``, ``cmd``), in the order
        the bag declares them."""
        return [seen[1] for seen in self.kinds.values() if seen is not None and seen[0] == kind]

    def clip(self, horizon_ns: int) -> None:
        """Drop every row stamped after ``horizon_ns``."""
        for key, rows in self.rows.items():
            self.rows[key] = rows.clipped(horizon_ns)
        for name, statuses in self.statuses.items():
            self.statuses[name] = [row for row in statuses if row[0] <= horizon_ns]
        for robot, states in self.states.items():
            keep = states.stamps_ns <= horizon_ns
            self.states[robot] = StateColumns(states.stamps_ns[keep], states.values[keep])
        self.command_delays = [row for row in self.command_delays if row[0] <= horizon_ns]


def _takeable(raw: bytes) -> bool:
    """Whether a follower takes this leader posture: it decodes and passes the follower's own
    validation (a corrupted copy does not)."""
    try:
        parse_leader_posture(cast(Any, TYPESTORE.deserialize_cdr(raw, JOINT_STATE_TYPE)), 1.0)
    except (*DECODE_ERRORS, BadMessageError):
        return False
    return True


def _command_takeable(raw: bytes) -> bool:
    """Whether a car takes this command: it decodes and passes the car's own validation, for
    the model whose drive joint it names (a corrupted copy does not)."""
    try:
        msg = cast(Any, TYPESTORE.deserialize_cdr(raw, JOINT_STATE_TYPE))
        (model,) = [m for m, joint in DRIVE_JOINTS.items() if joint in msg.name]
        parse_cmd_drive(msg, RobotParams(model, 1.0, 1.0))  # lengths do not decide validity
    except (*DECODE_ERRORS, BadMessageError, ValueError):
        return False
    return True


def _link_series(sent: Sequence[int] | IntArray, delivered: list[tuple[int, int, bool]],
                 origin_ns: int) -> LinkSeries:
    log, stamp, valid = (np.array(column) for column in zip(*delivered, strict=True))
    return LinkSeries((np.asarray(sent, dtype=np.int64) - origin_ns) / NS_PER_S,
                      (stamp.astype(np.int64) - origin_ns) / NS_PER_S,
                      (log.astype(np.int64) - origin_ns) / NS_PER_S, valid.astype(np.bool_))


def _columns(rows: _Rows, width: int, origin_ns: int) -> list[FloatArray]:
    """Rows sorted by stamp, as the stamp (s from ``origin_ns``) and ``width`` value columns."""
    by_stamp = np.argsort(rows.stamps, kind="stable")
    # In integer ns first: a wall-clock stamp as float seconds keeps only ~0.2 us.
    stamps = rows.stamps[by_stamp] - origin_ns
    values = rows.values[by_stamp].reshape(-1, width)
    return [stamps / NS_PER_S, *(values[:, i] for i in range(width))]


def _by_stamp(rows: list[tuple[int, StatusFields]],
              origin_ns: int) -> tuple[FloatArray, list[StatusFields]]:
    """One status name's samples sorted by stamp: the times (s from ``origin_ns``) and the
    statuses."""
    rows = sorted(rows, key=lambda row: row[0])
    return ((np.array([t for t, _ in rows], dtype=np.int64) - origin_ns) / NS_PER_S,
            [status for _, status in rows])


def _parsed(bag: Path, name: str, rows: list[tuple[int, StatusFields]],
            origin_ns: int) -> tuple[FloatArray, list[CarStatus]]:
    """One car status name's samples, sorted by stamp: the times (s from ``origin_ns``) and
    the records, read by the wire's own parser."""
    time, statuses = _by_stamp(rows, origin_ns)
    try:
        return time, [parse_car_status(status) for status in statuses]
    except BadMessageError as error:
        raise BagError(bag, f"status {name!r}: {error.detail}") from None


def _controller_series(states: StateColumns, origin_ns: int) -> ControllerSeries:
    by_stamp = np.argsort(states.stamps_ns, kind="stable")
    s = StateColumns(states.stamps_ns[by_stamp], states.values[by_stamp])
    k = ControllerKey
    return ControllerSeries(
        time=(s.stamps_ns - origin_ns) / NS_PER_S,
        position_error=s.column(k.POSITION_ERROR), heading_error=s.column(k.HEADING_ERROR),
        reference_x=s.column(k.REFERENCE_X), reference_y=s.column(k.REFERENCE_Y),
        reference_theta=s.column(k.REFERENCE_THETA), reference_phi=s.column(k.REFERENCE_PHI),
        mode=s.modes(), frame_switches=s.counts(k.FRAME_SWITCHES),
        saturated=s.flags(k.SATURATED), guarded=s.flags(k.GUARDED),
        blown_up=s.flags(k.BLOWN_UP), infeasible=s.flags(k.INFEASIBLE),
        diverged=s.flags(k.DIVERGED), rejected=s.counts(k.REJECTED),
        posture_age=s.column(k.POSTURE_AGE), solve_time=s.column(k.SOLVE_TIME),
        fallbacks=s.counts(k.FALLBACKS))


def _car_series(bag: Path, name: str, rows: list[tuple[int, StatusFields]],
                origin_ns: int) -> CarSeries:
    time, samples = _parsed(bag, name, rows, origin_ns)
    return CarSeries(time=time, jammed=np.array([s.jammed for s in samples], dtype=np.bool_),
                     jam_events=np.array([s.jam_events for s in samples], dtype=np.int64),
                     saturated=np.array([s.saturated for s in samples], dtype=np.bool_),
                     rejected=np.array([sum(s.rejected.values()) for s in samples],
                                       dtype=np.int64))


def _robot_series(bag: Path, robot: str, seen: _Collector, car: CarSeries,
                  origin_ns: int) -> RobotSeries:
    for kind, topic in (("odom", odom_topic(robot)), ("joints", joint_states_topic(robot))):
        if not len(seen.rows_of(kind, robot)):
            raise BagError(bag, f"no messages on {topic}")
    time, x, y, yaw, vx, vy, yaw_rate = _columns(seen.rows_of("odom", robot), 6, origin_ns)
    joint_time, steer, held_rate = _columns(seen.rows_of("joints", robot), 2, origin_ns)
    # Exact where the stamps coincide (np.interp returns the sample itself at a knot).
    phi = np.interp(time, joint_time, steer)
    # linear = V (cos phi, sin phi) in the body frame: V's sign is that of the projection.
    speed = np.hypot(vx, vy) * np.sign(vx * np.cos(phi) + vy * np.sin(phi))
    cmd_time, wheel_rate, omega = _columns(seen.rows_of("cmd", robot), 2, origin_ns)
    return RobotSeries(robot, time, x, y, np.unwrap(yaw), phi, speed, yaw_rate, cmd_time,
                       wheel_rate, omega, car, np.interp(time, joint_time, held_rate))


def _recorder_dropouts(bag: Path, seen: _Collector, robots: Sequence[str]) -> int | None:
    """The states the cars published up to their last status (``states_published``) that
    the bag lacks (an odometry and a joint state each); None if no car status says."""
    missing, counted = 0, False
    for robot in robots:
        rows = seen.statuses.get(car_status_name(robot))
        if not rows:
            continue
        stamp_ns, status = max(rows, key=lambda row: row[0])
        published = _parsed(bag, status.name, [(stamp_ns, status)], 0)[1][0].states_published
        if published is None:
            continue
        counted = True
        for kind in ("odom", "joints"):
            missing += published - int(np.count_nonzero(
                seen.rows_of(kind, robot).stamps <= stamp_ns))
    return missing if counted else None


def _empty_car() -> CarSeries:
    return CarSeries(np.zeros(0), np.zeros(0, dtype=np.bool_), np.zeros(0, dtype=np.int64),
                     np.zeros(0, dtype=np.bool_), np.zeros(0, dtype=np.int64))


class BatchTap:
    """The run a batch bag holds, collected while :func:`fwds_bringup.bag.batch_writer.
    write_sim_bag` writes it (its ``tap``): the same collection :func:`read_run` makes from
    the bag, without reading the bag back (the two are equal, tested)."""

    def __init__(self, bag: Path) -> None:
        self._bag = bag
        self._seen = _Collector(bag)

    def message(self, topic: str, msgtype: str, log_ns: int, raw: bytes) -> None:
        """A message the writer wrote."""
        if self._seen.wants(topic, msgtype):
            self._seen.take(topic, msgtype, log_ns, raw)

    def statuses(self, stamp_ns: int, statuses: Sequence[StatusFields]) -> None:
        """A ``/diagnostics`` message the writer wrote, as its status fields."""
        self._seen.wants(DIAGNOSTICS_TOPIC, DIAGNOSTIC_ARRAY_TYPE)
        self._seen.take_statuses(stamp_ns, statuses)

    def run(self, scenario_name: str, scenario_yaml: str) -> RunData:
        """The run, once written, with the scenario the bag's metadata names."""
        return _run_data(self._bag, self._seen, (scenario_name, scenario_yaml), None)


def _run_directory_scenario(bag_dir: Path) -> tuple[str, str] | None:
    """The name and text of the scenario ``fwds run`` left beside ``bag_dir``, for a bag whose
    recorder died before writing its metadata; None if there is none or it is not valid."""
    try:
        left = RunDirectory.of_bag(bag_dir).scenario
        text = left.read_text(encoding="utf-8")
        return parse_scenario(text, str(left)).name, text
    except (OSError, ConfigError):
        return None


def read_run(bag: Path) -> RunData:
    """Read the run recorded in ``bag``: a rosbag2 directory or a bare ``.mcap`` file.

    A bag whose MCAP file was cut short is read up to where it ends (see the module
    docstring). Raises :class:`BagError` if the bag is missing or damaged before any record,
    lacks the scenario in its metadata, a robot's odometry, joint states or command topic,
    the controller statuses, a leader, or a status key.
    """
    seen = _Collector(bag)
    streamed = stream_bag(bag, seen.wants, seen.take)
    truncation, metadata = streamed.truncation, streamed.metadata
    scenario: tuple[str, str] | None = None
    publishers: tuple[dict[str, str | bool], ...] = ()
    if metadata is not None and streamed.directory_metadata:
        scenario = _scenario_keys(bag, metadata)
        publishers = publisher_notes(bag, metadata.custom_data)
    elif metadata is not None:
        # A whole file's own copy of metadata.yaml; without our scenario it is analysed
        # without one.
        with contextlib.suppress(BagError):
            scenario = _scenario_keys(bag, metadata)
    if scenario is None and bag.is_dir():
        scenario = _run_directory_scenario(bag)
    try:
        return dataclasses.replace(_run_data(bag, seen, scenario or ("", ""), truncation),
                                   publishers=publishers)
    except BagError as exc:
        if truncation is None:
            raise
        raise BagError(bag, f"{exc.problem}; {truncation.text()}") from exc


def _run_data(bag: Path, seen: _Collector, scenario: tuple[str, str],
              truncation: Truncation | None) -> RunData:
    scenario_name, scenario_yaml = scenario
    seen.finish()
    odometry = seen.robots_with("odom")
    if not odometry:
        raise BagError(bag, f"no robot odometry topic (/<robot>/odom, {ODOMETRY_TYPE}) "
                            f"in the bag: a report needs one per robot")
    # The scenario's order, not the order topics first appeared (which DDS decides).
    order = _scenario_robots(scenario_yaml)
    robots = sorted(odometry, key=lambda r: order.index(r) if r in order else len(order))
    joints, commands = seen.robots_with("joints"), seen.robots_with("cmd")
    # A robot with joint states or commands but no odometry is missing too, not ignored.
    named = robots + [r for r in dict.fromkeys(joints + commands) if r not in robots]
    missing = [make(robot) for robot in named
               for present, make in ((odometry, odom_topic), (joints, joint_states_topic),
                                     (commands, cmd_drive_topic))
               if robot not in present]
    if missing:
        raise BagError(bag, f"the bag lacks topics a report needs: {', '.join(missing)}")
    if not any(robot in seen.states for robot in robots):
        raise BagError(bag, f"no controller state topic ({controller_state_topic('<robot>')},"
                            f" {JOINT_STATE_TYPE}): a report needs one per follower")
    if truncation is not None:
        # The last stamp every robot topic and controller reached: a common end to analyse to.
        stamps = [seen.rows_of(kind, robot).stamps.tolist()
                  for robot in robots for kind in ("odom", "joints", "cmd")]
        stamps += [seen.states[robot].stamps_ns.tolist() for robot in robots
                   if robot in seen.states]
        seen.clip(min(max(series) for series in stamps if series))
    origin_ns = seen.start_ns or 0
    followers = {robot: _controller_series(seen.states[robot], origin_ns)
                 for robot in robots if robot in seen.states}
    leaders = [robot for robot in robots if robot not in followers]
    if len(leaders) != 1:
        raise BagError(bag, f"expected one robot without a controller state (the "
                            f"leader), found {leaders}")
    cars = {robot: _car_series(bag, name, seen.statuses[name], origin_ns)
            if (name := car_status_name(robot)) in seen.statuses else _empty_car()
            for robot in robots}
    return RunData(
        bag=bag,
        scenario_name=scenario_name,
        scenario_yaml=scenario_yaml,
        leader=leaders[0],
        robots={robot: _robot_series(bag, robot, seen, cars[robot], origin_ns)
                for robot in robots},
        followers=followers,
        truncation=truncation,
        command_delays_ns=np.array([delay for _, delay in seen.command_delays], dtype=np.int64)
        if seen.start_ns else None,
        recorder_dropouts=_recorder_dropouts(bag, seen, robots),
        links={robot: _link_series(seen.sent, seen.delivered[robot], origin_ns)
               for robot in followers if seen.delivered.get(robot)},
        command_links={robot: _link_series(seen.rows_of("cmd", robot).stamps,
                                           seen.delivered_commands[robot], origin_ns)
                       for robot in followers if seen.delivered_commands.get(robot)},
    )
