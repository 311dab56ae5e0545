"""The leader's driver (docs/dds_stack.md): ``leader.drive`` on each leader state.

Publishes ``/<leader>/cmd_drive``, ``/formation/leader_posture``, ``/formation/markers`` and its
status on ``/diagnostics``; subscribes the leader's ``odom`` and ``joint_states`` (to drive it),
each follower's ``controller_state`` (its state and target, for the markers) and, in lockstep,
``/clock``.

- lockstep: step ``k`` is answered once the leader's state stamped ``t_k`` is in and ``/clock``
  has reached ``t_k``: the recorder publishes it once every car's state of the step is in, so
  no robot runs ahead of the others and no topic has more than one message of the run in
  flight. Markers every ``marker_period`` of sim time, once every follower's state of that
  step is in too; off the marker steps the states are skipped by their stamp (the
  subscriptions are raw, so they are not read).
- realtime: each leader state is answered as it comes, at profile time ``stamp - start``;
  markers and status on a wall-clock timer every ``marker_period``, drawing each follower's
  newest state since the last (read at the tick: a state superseded in between is never
  read). The posture
  publisher offers a QoS deadline of ``stale_timeout``, which must not exceed any follower's.

Run by hand: ``python -m fwds_sim.leader_node --ros-args --params-file FILE``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine, stepper
from fwds_kinematics.leader import (
    Circle,
    ConstantInputs,
    FigureEight,
    LeaderStep,
    Profile,
    Segment,
    Straight,
    Turn,
    drive,
)
from fwds_kinematics.obstacles import Obstacle
from fwds_kinematics.state import Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.clock import clock_ns
from fwds_sim.ros.gate import StartGate
from fwds_sim.ros.inputs import RejectionCounter, StampPairing, check_input_stamp
from fwds_sim.ros.origin import GuardedNode
from fwds_sim.ros.params import (
    ANY,
    NON_NEGATIVE,
    POSITIVE,
    Common,
    Parameters,
    Range,
    read_common,
    read_engine,
    read_obstacles,
    read_robot,
)
from fwds_sim.ros.qos import CLOCK_QOS, DATA_QOS, deadline_qos
from fwds_sim.ros.spin import run
from fwds_sim.wire.cmd_drive import cmd_drive_cdr
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    ROS_NAME,
    RunMode,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.controller_state import read_controller_state
from fwds_sim.wire.leader_posture import leader_posture_cdr
from fwds_sim.wire.markers import obstacle_shapes
from fwds_sim.wire.status import driver_status_cdr
from fwds_sim.wire.time import NS_PER_S

SEGMENT_KINDS = ("constant", "circle", "straight", "figure_eight")

Reading = msgs.OdomReading | msgs.JointReading


def _read_profile(p: Parameters) -> Profile:
    """The profile from its parallel arrays, one entry a segment (unused entries 0 or "")."""
    kinds = p.strings("profile.kind", "segment kinds: " + ", ".join(SEGMENT_KINDS))
    count = len(kinds)
    if count == 0 or any(k not in SEGMENT_KINDS for k in kinds):
        raise p.error("profile.kind", "a non-empty array of " + ", ".join(SEGMENT_KINDS), kinds)

    def column(name: str, description: str, valid: Range = ANY, *, infinite: bool = False
               ) -> tuple[float, ...]:
        values = p.numbers(f"profile.{name}", description, valid, infinite=infinite)
        if len(values) != count:
            raise p.error(f"profile.{name}", f"{count} entries, one per profile.kind", values)
        return values

    durations = column("duration", "segment durations (s; inf for the last)", POSITIVE,
                       infinite=True)
    nu = column("nu", "constant: drive speed (m/s)")
    omega = column("omega", "constant: steering rate (rad/s)")
    speed = column("speed", "circle, straight, figure_eight: front-point speed (m/s)")
    radius = column("radius", "circle: radius (m)", NON_NEGATIVE)
    period = column("period", "figure_eight: period of one eight (s)", NON_NEGATIVE)
    turns = p.strings("profile.turn", "circle: left or right")
    if len(turns) != count:
        raise p.error("profile.turn", f"{count} entries, one per profile.kind", turns)
    if not all(math.isfinite(d) for d in durations[:-1]):
        raise p.error("profile.duration", "finite durations but for the last", durations)
    segments: list[Segment] = []
    for i, kind in enumerate(kinds):
        duration = math.inf if i == count - 1 else durations[i]
        if kind == "constant":
            segments.append(ConstantInputs(nu[i], omega[i], duration))
        elif kind == "circle":
            if radius[i] <= 0.0 or turns[i] not in (t.value for t in Turn):
                raise p.error(f"profile (segment {i}, circle)",
                              "radius > 0 and turn left or right", (radius[i], turns[i]))
            segments.append(Circle(speed[i], radius[i], Turn(turns[i]), duration))
        elif kind == "straight":
            segments.append(Straight(speed[i], duration))
        else:
            if period[i] <= 0.0:
                raise p.error("profile.period", f"> 0 for segment {i} (figure_eight)", period)
            segments.append(FigureEight(speed[i], period[i], duration))
    return Profile(tuple(segments))


@dataclass(frozen=True)
class DriverConfig:
    """The leader driver's parameters (docs/dds_stack.md, "Parameters")."""

    common: Common
    """``common.robot`` is the leader."""
    robot: RobotParams
    profile: Profile
    robots: tuple[str, ...]
    """Every robot of the run, the leader included."""
    wheelbases: tuple[float, ...]
    marker_period: float
    stale_timeout: float
    """Realtime (s): older leader states are rejected; the posture's offered QoS deadline."""
    engine: Engine = DEFAULT_ENGINE
    """Which step functions limit the leader's commands
    (:func:`fwds_kinematics.compiled.engine.stepper`)."""
    obstacles: tuple[Obstacle, ...] = ()
    """The scenario's obstacles, drawn in the markers."""

    @staticmethod
    def read(p: Parameters) -> DriverConfig:
        """Declare, read and check the parameters (raises ConfigError)."""
        common = read_common(p)
        robot = read_robot(p)
        profile = _read_profile(p)
        robots = p.strings("robots", "every robot's name, the leader included (markers)")
        if (common.robot not in robots or len(set(robots)) != len(robots)
                or not all(ROS_NAME.match(r) for r in robots)):
            raise p.error("robots", f"distinct robot names including the leader "
                          f"{common.robot!r}", list(robots))
        wheelbases = p.numbers("wheelbases", "each robot's wheelbase (m), as robots",
                               POSITIVE)
        if len(wheelbases) != len(robots):
            raise p.error("wheelbases", f"{len(robots)} entries, one per robot",
                          list(wheelbases))
        marker_period = p.number("marker_period", "markers period (s)", 0.1, POSITIVE)
        stale_timeout = p.number("stale_timeout", "realtime: older leader states are "
                                 "rejected; the posture's offered QoS deadline (s)", 0.5,
                                 POSITIVE)
        engine = read_engine(p)
        obstacles = read_obstacles(p)
        clock = [CLOCK_TOPIC] if common.mode is RunMode.LOCKSTEP else []
        states = [controller_state_topic(r) for r in robots if r != common.robot]
        common.check_topics(
            p, [cmd_drive_topic(common.robot), LEADER_POSTURE_TOPIC, MARKERS_TOPIC,
                DIAGNOSTICS_TOPIC],
            [odom_topic(common.robot), joint_states_topic(common.robot), *states, *clock])
        p.reject_unknown()
        return DriverConfig(common, robot, profile, robots, wheelbases, marker_period,
                            stale_timeout, engine, obstacles)


@dataclass(frozen=True)
class _Shown:
    """What the markers show of one robot: its posture and, for a follower, its target (m)."""

    posture: Posture
    target: tuple[float, float] | None


class LeaderDriverNode(GuardedNode):
    """The leader's driver: one per run. ``node_name`` and ``kwargs`` go to ``rclpy.Node``."""

    def __init__(self, node_name: str = "leader_driver", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        # A refusal leaves the node to the process's exit (spin.run_nodes says why).
        self.config = DriverConfig.read(Parameters(self))
        c = self.config
        leader = c.common.robot
        self._limit = stepper(c.engine, c.robot,
                              notice=self.get_logger().warning  # type: ignore[no-untyped-call]
                              ).saturate
        self._followers = [r for r in c.robots if r != leader]
        self._lockstep = c.common.mode is RunMode.LOCKSTEP
        self._marker_every = max(1, round(c.marker_period / c.common.dt))
        self._rejections = RejectionCounter(self)
        self._step = 0
        """Lockstep: the step k the driver waits for."""
        self._start_ns = 0
        self._clock_ns = -1
        self._theta: float | None = None
        """The leader's heading at its last state, to unwrap the quaternion's (rad)."""
        self._last: LeaderStep | None = None
        self._state = StampPairing[Reading](("odom", "joints"))
        self._posture: Posture | None = None
        """Lockstep: the leader's posture of the step waited for, once in; realtime: its
        latest."""
        self._wheel_angle = 0.0
        self._seen: dict[str, _Shown] = {}
        """Realtime: each follower's latest state."""
        self._unread: dict[str, bytes] = {}
        """Realtime: each follower's newest state since the markers' last tick, unread."""
        self._marker_inputs = StampPairing[_Shown](c.robots)
        self._obstacles = obstacle_shapes(c.obstacles)
        self._artists = {r: msgs.Artist(r, d, rgb) for r, d, rgb in zip(
            c.robots, c.wheelbases, msgs.robot_colours(len(c.robots) - 1), strict=True)}

        outputs = c.common.output_qos
        posture_qos = outputs if self._lockstep else deadline_qos(c.stale_timeout,
                                                                  c.common.output_spec)
        self._cmd_pub = self.create_publisher(JointState, cmd_drive_topic(leader), outputs)
        self._posture_pub = self.create_publisher(JointState, LEADER_POSTURE_TOPIC, posture_qos)
        self._markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, outputs)
        self._status_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, outputs)
        self._origins = self.guard_inputs(c.common.sources, self._rejections, self._status_now)
        subscribe = self._origins.subscribe
        self._subs = [
            # Raw: the readers take the contract's CDR in place (msgs.parse_*).
            subscribe(Odometry, odom_topic(leader), self._on_odom, c.common.input_qos,
                      raw=True),
            subscribe(JointState, joint_states_topic(leader), self._on_joints,
                      c.common.input_qos, raw=True),
            *(subscribe(JointState, controller_state_topic(f), self._state_taker(f), DATA_QOS,
                        raw=True) for f in self._followers)]
        if self._lockstep:
            self._subs.append(subscribe(Clock, CLOCK_TOPIC, self._on_clock, CLOCK_QOS))
        self._gate = StartGate(self, [self._cmd_pub, self._posture_pub, self._markers_pub,
                                      self._status_pub], self._subs, c.common, self._on_start)

    # --- inputs ------------------------------------------------------------------------------

    def _on_odom(self, msg: bytes) -> None:
        leader = self.config.common.robot
        self._take(odom_topic(leader), "odom", lambda: msgs.parse_odometry(msg, leader))

    def _on_joints(self, msg: bytes) -> None:
        self._take(joint_states_topic(self.config.common.robot), "joints",
                   lambda: msgs.parse_joint_states(msg, self.config.robot.model))

    def _take(self, topic: str, kind: str, parse: Callable[[], Reading]) -> None:
        try:
            reading = parse()
            self._check_stamp(reading.stamp_ns)
        except msgs.BadMessageError as error:
            self._reject(topic, error)
            return
        state = self._state.put(kind, reading.stamp_ns, reading)
        if state is None:
            return
        odom, joints = state["odom"], state["joints"]
        assert isinstance(odom, msgs.OdomReading) and isinstance(joints, msgs.JointReading)
        self._posture = self._unwrapped(msgs.car_posture(odom, joints))
        self._wheel_angle = joints.wheel_angle
        if self._lockstep:
            self._lockstep_answer()
        elif self._gate.started:
            self._answer(odom.stamp_ns, (odom.stamp_ns - self._start_ns) / NS_PER_S,
                         self.config.common.period, self._posture)

    def _check_stamp(self, stamp_ns: int) -> None:
        expected = (self._step, self._step_ns(self._step)) if self._lockstep else None
        check_input_stamp(stamp_ns, expected, lambda: clock_ns(self.get_clock()),
                          self.config.stale_timeout)

    def _unwrapped(self, posture: Posture) -> Posture:
        """The leader's heading continued from its last state (the quaternion wraps it)."""
        theta = float(posture.theta)
        if self._theta is not None:
            theta = self._theta + math.remainder(theta - self._theta, math.tau)
        self._theta = theta
        return replace(posture, theta=np.array(theta))

    def _state_taker(self, follower: str) -> Callable[[bytes], None]:
        def take(raw: bytes) -> None:
            if not self._lockstep:
                self._unread[follower] = raw  # read at the markers' tick, if still newest
                return
            stamp_ns = msgs.header_stamp_ns(raw)
            if self._is_marker_step(stamp_ns):  # lockstep reads them only for the markers
                self._read_state(follower, stamp_ns, raw)
        return take

    def _read_state(self, follower: str, stamp_ns: int, raw: bytes) -> None:
        """A follower's state and target in its controller state, for the markers."""
        try:
            parsed = read_controller_state(raw)
        except msgs.BadMessageError as error:
            self._reject(controller_state_topic(follower), error)
            return
        state, ref = parsed.state, parsed.reference
        if not all(math.isfinite(float(v)) for v in (state.x, state.y, state.theta)):
            return  # no state answered yet: nothing to draw
        shown = _Shown(state, (float(ref.x), float(ref.y)))
        if self._lockstep:
            self._marker_put(follower, stamp_ns, shown)
        else:
            self._seen[follower] = shown

    def _on_clock(self, msg: Clock) -> None:
        self._clock_ns = msgs.parse_clock(msg)
        self._lockstep_answer()

    def _reject(self, topic: str, error: msgs.BadMessageError) -> None:
        self._rejections.reject(topic, error)
        self._status_now()

    def _status_now(self) -> None:
        """Publish the status at once (a rejection, a conflict), once started."""
        if self._gate.started:
            self._publish_status(self._step_ns(self._step) if self._lockstep
                                 else clock_ns(self.get_clock()))

    # --- answering ---------------------------------------------------------------------------

    def _on_start(self, start: Header) -> None:
        if self._lockstep:
            self._lockstep_answer()
            return
        self._start_ns = msgs.from_time(start.stamp)
        self.create_timer(self.config.marker_period, self._realtime_markers)

    def _lockstep_answer(self) -> None:
        """Answer step k if the leader's state of it is in and the clock has reached it."""
        c = self.config
        stamp_ns = self._step_ns(self._step)
        if not self._gate.started or self._posture is None or self._clock_ns < stamp_ns:
            return
        posture, self._posture = self._posture, None
        self._answer(stamp_ns, self._step * c.common.dt, c.common.dt, posture)
        if self._step % self._marker_every == 0:
            self._publish_status(stamp_ns)
            self._marker_put(c.common.robot, stamp_ns, _Shown(posture, None))
        self._step += 1

    def _answer(self, stamp_ns: int, t: float, dt: float, posture: Posture) -> None:
        """Drive the leader from ``posture`` at profile time ``t`` (s): command and posture."""
        c = self.config
        step = drive(c.profile, c.robot, posture, t, dt, self._limit)
        self._last = step
        self._cmd_pub.publish(cmd_drive_cdr(c.robot, stamp_ns, step.command))
        self._posture_pub.publish(leader_posture_cdr(c.robot, stamp_ns, step.motion,
                                                     step.command, self._wheel_angle))

    # --- markers and status --------------------------------------------------------------------

    def _is_marker_step(self, stamp_ns: int) -> bool:
        k = round(stamp_ns / (self.config.common.dt * NS_PER_S))
        return self._step_ns(k) == stamp_ns and k % self._marker_every == 0

    def _marker_put(self, robot: str, stamp_ns: int, shown: _Shown) -> None:
        inputs = self._marker_inputs.put(robot, stamp_ns, shown)
        if inputs is not None:
            self._publish_markers(stamp_ns, inputs)

    def _realtime_markers(self) -> None:
        now_ns = clock_ns(self.get_clock())
        for follower, raw in self._unread.items():
            self._read_state(follower, now_ns, raw)
        self._unread.clear()
        self._publish_status(now_ns)
        if self._posture is not None and len(self._seen) == len(self._followers):
            leader = {self.config.common.robot: _Shown(self._posture, None)}
            self._publish_markers(now_ns, {**leader, **self._seen})

    def _publish_markers(self, stamp_ns: int, shown: dict[str, _Shown]) -> None:
        shapes = [s for robot in self.config.robots for s in self._artists[robot].shapes(
            shown[robot].posture, shown[robot].target)] + self._obstacles
        self._markers_pub.publish(msgs.marker_array_cdr(stamp_ns, shapes))

    def _publish_status(self, stamp_ns: int) -> None:
        last = self._last
        status = msgs.DriverStatus(self.config.common.robot,
                                   last is not None and bool(last.saturated),
                                   last is not None and bool(last.jammed),
                                   self._rejections.counts(), self._origins.conflicts())
        self._status_pub.publish(driver_status_cdr(stamp_ns, status))

    def _step_ns(self, k: int) -> int:
        return msgs.nanoseconds(k * self.config.common.dt)


NODE_CLASS = LeaderDriverNode
"""The node this module runs (a process hosting several nodes makes them by it)."""


def main(args: list[str] | None = None) -> None:
    """Console script ``leader_driver``."""
    raise SystemExit(run(LeaderDriverNode, args))


if __name__ == "__main__":
    main()
