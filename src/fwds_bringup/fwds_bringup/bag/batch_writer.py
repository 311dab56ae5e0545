"""Write a batch run (:class:`~fwds_kinematics.batch.SimResult`) as a rosbag2 bag.

The bag carries the topics of a live run (docs/dds_stack.md, "Topics"; every name from
:mod:`fwds_sim.wire.contract`), without rclpy: the fixed-layout topics (clock, odometry, joint
states, commands, leader posture, controller states) packed a whole topic at once by each
message's module in :mod:`fwds_sim.wire` into the bytes the nodes publish (tested), the
diagnostics written from their status fields by :mod:`fwds_sim.wire.status`
(the same bytes, tested), the markers by :mod:`fwds_sim.wire.markers` as the leader
driver publishes them; so reports, replay and Foxglove treat a batch run and a run recorded
over DDS alike. Format: a rosbag2 directory, version 9,
MCAP storage, CDR, no compression; the scenario's YAML text and name in the metadata's
``custom_data`` (:data:`SCENARIO_KEY`, :data:`SCENARIO_NAME_KEY`). Time is sim time from 0:
sample ``k`` at ``t_k`` (s) is logged and stamped at ``round(t_k * 1e9)`` ns.

Per sample: ``/clock``; per robot odometry, joint states and the command answering that
sample; the leader's broadcast posture; per follower its controller state
(:mod:`fwds_sim.wire.controller_state`, packed a whole topic at once) and, when due as the
node sends it (:class:`fwds_sim.wire.status.HealthThrottle`), its controller status. Every
``status_period`` one car status per robot, every ``marker_period`` the markers.

A sample's odometry and joint velocities are those of the command answering it (the input the
car holds from ``t_k`` on); a live car, which publishes state ``k`` before that command exists,
reports the command it held up to ``t_k`` (docs/dds_stack.md, "Lockstep").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer

from fwds_bringup.bag.format import TYPESTORE, offered
from fwds_bringup.bag.keys import SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_kinematics.arrays import BoolArray, FloatArray, IntArray
from fwds_kinematics.batch import FollowerTrace, Formation, LinkTrace, RobotTrace, SimResult
from fwds_kinematics.chains import broadcast_motion
from fwds_kinematics.link import CorruptionKind
from fwds_kinematics.models import MODELS
from fwds_kinematics.retune import controller_at
from fwds_kinematics.state import DriveInput, Posture, RobotParams
from fwds_sim.wire.car_state import CarState
from fwds_sim.wire.clock import clock_payloads
from fwds_sim.wire.cmd_drive import cmd_drive_payloads
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    CLOCK_TYPE,
    DIAGNOSTIC_ARRAY_TYPE,
    DIAGNOSTICS_TOPIC,
    JOINT_STATE_TYPE,
    LEADER_POSTURE_TOPIC,
    MARKER_ARRAY_TYPE,
    MARKERS_TOPIC,
    ODOMETRY_TYPE,
    Carried,
    ControllerKey,
    Mode,
    broadcast_topic,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    link_topics,
    odom_topic,
)
from fwds_sim.wire.controller_state import STATE_NAMES, controller_state_payloads, mode_code
from fwds_sim.wire.damage import damage
from fwds_sim.wire.errors import RejectReason
from fwds_sim.wire.joint_states import joint_states_payloads
from fwds_sim.wire.leader_posture import leader_posture_payloads
from fwds_sim.wire.markers import Artist, marker_array_cdr, obstacle_shapes, robot_colours
from fwds_sim.wire.odometry import odometry_payloads
from fwds_sim.wire.qos import QOS, QosKind
from fwds_sim.wire.status import (
    CarStatus,
    ControllerStatus,
    HealthThrottle,
    StatusFields,
    car_fields,
    controller_fields,
    controller_health,
    diagnostic_array_cdr,
)
from fwds_sim.wire.time import NS_PER_S

_DATA_QOS = offered(QOS[QosKind.DATA])
_CLOCK_QOS = offered(QOS[QosKind.CLOCK])



@dataclass(frozen=True)
class _Car:
    """One robot's trace and car, with what the per-sample messages need beyond the trace."""

    name: str
    robot: RobotParams
    trace: RobotTrace
    wheel_angle: FloatArray
    """The drive wheel's angle (rad) at each sample: the sum of the earlier steps."""
    jam_events: list[int]
    """Jams so far (rising edges of ``jammed``) at each sample."""
    sent: DriveInput
    """The commands sent to it, one per sample (what it applied, but over a command link)."""
    command_link: LinkTrace | None = None

    def state(self, k: int) -> CarState:
        p, c = self.trace.posture, self.trace.command
        return CarState(Posture(p.x[k], p.y[k], p.theta[k], p.phi[k]),
                        DriveInput(c.nu[k], c.omega[k]), bool(self.trace.jammed[k]),
                        float(self.wheel_angle[k]))


def _car(trace: RobotTrace, robot: RobotParams, time: FloatArray,
         follower: FollowerTrace | None = None) -> _Car:
    wheel_rate = trace.command.nu / robot.wheel_radius
    # Sample k's command is applied over [t_k, t_k+1): the angle at t_k sums the earlier steps.
    wheel_angle = np.concatenate(([0.0], np.cumsum(wheel_rate[:-1] * np.diff(time))))
    jammed: BoolArray = trace.jammed
    rising = jammed & ~np.concatenate(([False], jammed[:-1]))
    sent = trace.command
    if follower is not None and follower.sent_command is not None:
        sent = follower.sent_command
    return _Car(trace.name, robot, trace, wheel_angle, np.cumsum(rising).tolist(), sent,
                None if follower is None else follower.command_link)


_CORRUPTION_REASON = {CorruptionKind.NAN: RejectReason.NOT_FINITE,
                      CorruptionKind.BITS: RejectReason.MISSING_JOINT}
"""The reason a node gives for refusing a posture or a command damaged so
(:mod:`fwds_sim.wire.damage`, tested)."""


def _rejections(link: LinkTrace, k: int) -> dict[RejectReason, int]:
    """What a link made its receiver drop by sample ``k``, by the node's reasons."""
    counts = {RejectReason.DUPLICATE: link.duplicates[k],
              RejectReason.OUT_OF_ORDER: link.out_of_order[k],
              _CORRUPTION_REASON[link.spec.corruption]: link.corrupted[k]}
    return {reason: int(n) for reason, n in counts.items() if n}


@dataclass(frozen=True)
class _Settings:
    """What a follower's formation operations set at each step: its slot ``(l, varphi)``
    (steps + 1, 2), law and the robot it follows."""

    slots: FloatArray
    laws: list[str]
    follows: list[str]

    def at(self, k: int) -> tuple[tuple[float, float], str, str]:
        return (float(self.slots[k, 0]), float(self.slots[k, 1])), self.laws[k], self.follows[k]


def _settings(formation: Formation, steps: int, dt: float) -> list[_Settings]:
    """Each follower's :class:`_Settings` (as its controller node's status reports them)."""
    names = [formation.leader.name, *(f.name for f in formation.followers)]
    sources = formation.source_table(steps)
    found = []
    for i, (spec, table, schedule) in enumerate(zip(
            formation.followers, formation.slot_tables(steps, dt),
            formation.controller_schedules(), strict=True)):
        slots = (np.tile([float(spec.slot.distance), float(spec.slot.bearing)], (steps + 1, 1))
                 if table is None else table[:, :2])
        laws = [controller_at(schedule, k).name.value for k in range(steps + 1)]
        found.append(_Settings(slots, laws, [names[j + 1] for j in sources[:, i].tolist()]))
    return found


def _controller_status(trace: FollowerTrace, k: int, settings: _Settings) -> ControllerStatus:
    ref, own, diverged = trace.reference, trace.car.posture, bool(trace.diverged[k])
    link = trace.link
    slot, law, follows = settings.at(k)
    return ControllerStatus(
        robot=trace.car.name, position_error=float(trace.position_error[k]),
        heading_error=float(trace.heading_error[k]),
        reference=Posture(ref.x[k], ref.y[k], ref.theta[k], ref.phi[k]),
        state=Posture(own.x[k], own.y[k], own.theta[k], own.phi[k]),
        mode=_mode(trace, k),
        frame_switches=int(trace.frame_switches[k]), saturated=bool(trace.car.saturated[k]),
        guarded=bool(trace.guarded[k]), blown_up=bool(trace.blown_up[k]),
        infeasible=bool(trace.infeasible[k]), diverged=diverged,
        rejected={} if link is None else _rejections(link, k),
        # Without a link, step k answers the posture sent at t_k.
        posture_age=0.0 if link is None else float(link.age[k]),
        slot=slot, law=law, follows=follows, yields_to=_yields_to(trace, k),
        solve_time=math.nan if trace.planner is None else float(trace.planner.solve_time[k]),
        fallbacks=0 if trace.planner is None else int(trace.planner.fallbacks[k]))


def _yields_to(trace: FollowerTrace, k: int) -> str:
    """In separation hold or deadlock, whom the tightest barrier was with."""
    safety = trace.safety
    return safety.binding[k] if safety is not None and safety.hold[k] else ""


def _mode(trace: FollowerTrace, k: int) -> str:
    """The controller's mode at sample ``k``, as its node says it: stopped once diverged,
    stale input, then the safety filter's deadlock and separation hold, else tracking."""
    safety = trace.safety
    if trace.diverged[k]:
        return Mode.STOPPED
    if trace.link is not None and trace.link.stale[k]:
        return Mode.STALE_INPUT
    if safety is not None and safety.deadlock[k]:
        return Mode.DEADLOCK
    return Mode.SEPARATION_HOLD if safety is not None and safety.hold[k] else Mode.TRACKING


def controller_state_cdr(trace: FollowerTrace, stamps: IntArray) -> list[bytes]:
    """Every sample's controller state: :func:`_controller_status`'s numbers, a whole topic
    at once."""
    link, diverged, planner = trace.link, trace.diverged, trace.planner
    none = np.zeros(len(stamps))
    ref, own = trace.reference, trace.car.posture
    k = ControllerKey
    columns = {
        k.POSITION_ERROR: trace.position_error, k.HEADING_ERROR: trace.heading_error,
        k.REFERENCE_X: ref.x, k.REFERENCE_Y: ref.y, k.REFERENCE_THETA: ref.theta,
        k.REFERENCE_PHI: ref.phi, k.STATE_X: own.x, k.STATE_Y: own.y,
        k.STATE_THETA: own.theta, k.STATE_PHI: own.phi,
        k.MODE: [mode_code(_mode(trace, i)) for i in range(len(stamps))],
        k.FRAME_SWITCHES: trace.frame_switches, k.SATURATED: trace.car.saturated,
        k.GUARDED: trace.guarded, k.BLOWN_UP: trace.blown_up, k.INFEASIBLE: trace.infeasible,
        k.DIVERGED: diverged, k.POSTURE_AGE: none if link is None else link.age,
        k.REJECTED: none if link is None else (link.duplicates + link.out_of_order
                                               + link.corrupted),
        k.SOLVE_TIME: np.full(len(stamps), np.nan) if planner is None else planner.solve_time,
        k.FALLBACKS: none if planner is None else planner.fallbacks}
    return controller_state_payloads(stamps, np.column_stack(
        [np.asarray(columns[name], dtype=np.float64) for name in STATE_NAMES]))


def _car_status(car: _Car, k: int) -> CarStatus:
    """The car's status sent with state ``k``, as the car node sends it: what its step from
    state ``k - 1`` did (limits, jam, command timeout, copies refused), nothing at k = 0."""
    if k == 0:
        return CarStatus(car.name, jammed=False, jam_events=0, saturated=False, timed_out=False,
                         rejected={}, states_published=1)
    link, step = car.command_link, k - 1
    return CarStatus(car.name, jammed=bool(car.trace.jammed[step]),
                     jam_events=car.jam_events[step],
                     saturated=bool(car.trace.car_saturated[step]),
                     timed_out=link is not None and bool(link.stale[step]),
                     rejected={} if link is None else _rejections(link, step),
                     states_published=k + 1)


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


class Tap(Protocol):
    """Sees what the writer writes, as it writes it: each message, but the ``/diagnostics``
    ones as the status fields their bytes encode (:mod:`fwds_sim.wire.status` reads them
    back equal), so a batch run is analysed without reading its bag back."""

    def message(self, topic: str, msgtype: str, log_ns: int, raw: bytes) -> None:
        """A message on ``topic`` of ``msgtype``, logged at ``log_ns`` (ns)."""

    def statuses(self, stamp_ns: int, statuses: Sequence[StatusFields]) -> None:
        """One ``/diagnostics`` message, stamped and logged at ``stamp_ns`` (ns)."""


def write_sim_bag(
    result: SimResult,
    formation: Formation,
    scenario_name: str,
    scenario_yaml: str,
    bag_dir: Path,
    *,
    marker_period: float = 0.1,
    status_period: float = 0.1,
    tap: Tap | None = None,
) -> None:
    """Write ``result`` (a single scenario of ``formation``) as a bag at ``bag_dir``, showing
    each message to ``tap`` too, if given.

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
    cars = _cars(result, formation)
    artists = [Artist(car.name, car.robot.wheelbase, rgb)
               for car, rgb in zip(cars, robot_colours(len(result.followers)), strict=True)]
    targets: list[FollowerTrace | None] = [None, *result.followers]

    writer = Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data(SCENARIO_KEY, scenario_yaml)
    writer.set_custom_data(SCENARIO_NAME_KEY, scenario_name)
    writer.open()
    try:
        def connect(topic: str, msgtype: str, qos: Qos = _DATA_QOS) -> Connection:
            return writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                         offered_qos_profiles=[qos])

        clock = connect(CLOCK_TOPIC, CLOCK_TYPE, _CLOCK_QOS)
        per_car = [(connect(odom_topic(c.name), ODOMETRY_TYPE),
                    connect(joint_states_topic(c.name), JOINT_STATE_TYPE),
                    connect(cmd_drive_topic(c.name), JOINT_STATE_TYPE)) for c in cars]
        posture = connect(LEADER_POSTURE_TOPIC, JOINT_STATE_TYPE)
        broadcasts = [connect(broadcast_topic(name), JOINT_STATE_TYPE)
                      for name in formation.broadcasters()]
        states = [connect(controller_state_topic(f.car.name), JOINT_STATE_TYPE)
                  for f in result.followers]
        diagnostics = connect(DIAGNOSTICS_TOPIC, DIAGNOSTIC_ARRAY_TYPE)
        markers = connect(MARKERS_TOPIC, MARKER_ARRAY_TYPE)

        def put(connection: Connection, ns: int, raw: bytes) -> None:
            writer.write(connection, ns, raw)
            if tap is not None:
                tap.message(connection.topic, connection.msgtype, ns, raw)

        def put_statuses(ns: int, statuses: list[StatusFields]) -> None:
            writer.write(diagnostics, ns, diagnostic_array_cdr(ns, statuses))
            if tap is not None:
                tap.statuses(ns, statuses)

        # The fixed layouts, packed a topic at a time (fwds_sim.wire.cdr); the rest per message.
        packed = _fixed_layout_cdr(cars, time, formation.broadcasters())
        fixed = [(connection, packed[connection.topic]) for connection in
                 [clock, *(c for topics in per_car for c in topics), posture, *broadcasts]]
        stamps = _nanoseconds(time)
        fixed += [(connection, controller_state_cdr(follower, stamps))
                  for connection, follower in zip(states, result.followers, strict=True)]
        health = [HealthThrottle() for _ in result.followers]
        settings = _settings(formation, len(time) - 1, dt)
        walls = obstacle_shapes(formation.obstacles)
        arrivals = _arrivals(result, packed, dt, connect)
        for k, ns in enumerate(stamps.tolist()):
            for connection, payloads in fixed:
                put(connection, ns, payloads[k])
            for connection, raw in arrivals.get(k, ()):
                put(connection, ns, raw)
            for follower, throttle, setting in zip(result.followers, health, settings,
                                                   strict=True):
                status = _controller_status(follower, k, setting)
                if throttle.due(ns, controller_health(status)):
                    put_statuses(ns, [controller_fields(status)])
            if k % status_stride == 0:
                put_statuses(ns, [car_fields(_car_status(car, k)) for car in cars])
            if k % marker_stride == 0:
                shown = [s for car, artist, target in zip(cars, artists, targets, strict=True)
                         for s in artist.shapes(car.state(k).posture, None if target is None
                                                else (float(target.reference.x[k]),
                                                      float(target.reference.y[k])))]
                put(markers, ns, marker_array_cdr(ns, [*shown, *walls]))
    finally:
        writer.close()


def _arrivals(result: SimResult, packed: dict[str, list[bytes]], dt: float,
              connect: Callable[[str, str], Connection]
              ) -> dict[int, list[tuple[Connection, bytes]]]:
    """By the step at which they were used, the copies each impaired link delivered (of the
    leader's posture and of a follower's commands, on the link's delivered topic), corrupted
    ones damaged as the link damaged them; copies due after the run's last sample are not in
    the bag."""
    due: dict[int, list[tuple[Connection, bytes]]] = {}
    for follower in result.followers:
        for link, carried in ((follower.link, Carried.POSTURE),
                              (follower.command_link, Carried.COMMAND)):
            if link is None:
                continue
            topics = link_topics(follower.car.name, carried)
            connection = connect(topics.delivered, JOINT_STATE_TYPE)
            for copy in link.deliveries:
                raw = packed[topics.sent][copy.index]
                if copy.corrupted:
                    raw = damage(raw, link.spec.corruption, copy.damage)
                due.setdefault(copy.step(dt), []).append((connection, raw))
    return due


def _nanoseconds(time: FloatArray) -> IntArray:
    """Sample times (s) as integer nanoseconds, ``round(t * 1e9)``."""
    return np.rint(time * NS_PER_S).astype(np.int64)


def _cars(result: SimResult, formation: Formation) -> list[_Car]:
    return [_car(result.leader, formation.leader.robot, result.time)] + [
        _car(f.car, spec.robot, result.time, f)
        for f, spec in zip(result.followers, formation.followers, strict=True)]


def fixed_layout_cdr(result: SimResult, formation: Formation) -> dict[str, list[bytes]]:
    """The CDR of every sample's message on each fixed-layout topic of the bag (clock; each
    robot's odometry, joint states and command; the leader's posture and each followed
    follower's), by topic name: the
    bytes the nodes' encoders serialize to, packed a whole topic at a time."""
    _check(result, formation)
    return _fixed_layout_cdr(_cars(result, formation), result.time, formation.broadcasters())


def _fixed_layout_cdr(cars: list[_Car], time: FloatArray,
                      broadcasting: tuple[str, ...]) -> dict[str, list[bytes]]:
    stamps = _nanoseconds(time)
    packed = {CLOCK_TOPIC: clock_payloads(stamps)}
    for car in cars:
        p, c = car.trace.posture, car.trace.command
        packed[odom_topic(car.name)] = odometry_payloads(car.name, car.robot, stamps, p,
                                                         _speed(car))
        packed[joint_states_topic(car.name)] = joint_states_payloads(
            car.robot, stamps, p.phi, car.wheel_angle, c.nu, c.omega)
        packed[cmd_drive_topic(car.name)] = cmd_drive_payloads(car.robot, stamps, car.sent.nu,
                                                               car.sent.omega)
    leader = cars[0]
    p, c = leader.trace.posture, leader.trace.command
    packed[LEADER_POSTURE_TOPIC] = leader_posture_payloads(
        leader.robot, stamps, p, leader.wheel_angle, _speed(leader), c.nu, c.omega)
    for car in (car for car in cars if car.name in broadcasting):
        # What its controller broadcast: its posture under the command it sent.
        p = car.trace.posture
        told = broadcast_motion(car.robot, p, car.sent)
        packed[broadcast_topic(car.name)] = leader_posture_payloads(
            car.robot, stamps, p, car.wheel_angle, np.asarray(told.speed), car.sent.nu,
            car.sent.omega)
    return packed


def _speed(car: _Car) -> FloatArray:
    """The front point's speed (m/s) at each sample, 0 when jammed (as
    :func:`~fwds_sim.wire.car_state.front_speed`)."""
    p, c = car.trace.posture, car.trace.command
    moving = np.asarray(MODELS[car.robot.model].front_speed(c.nu, p.phi), dtype=np.float64)
    return np.where(car.trace.jammed, 0.0, moving)
