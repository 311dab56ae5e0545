"""One simulated car (docs/dds_stack.md): ``integrate.advance`` on its drive commands.

Publishes ``/<robot>/odom``, ``/<robot>/joint_states`` and its car status on ``/diagnostics``;
subscribes ``/<robot>/cmd_drive``. A published state carries the command the car holds (the
input it integrated up to the state's time, after limits, zero before the first one).

- lockstep: state 0 on start; each command stamped with the current state's time ``t_k``
  advances the car by ``dt`` and publishes state ``k + 1`` (up to ``steps``); a command with
  any other stamp is rejected and counted. Car status every ``status_period`` of sim time.
- realtime: a wall-clock timer at ``rate_hz`` integrates the elapsed time with the latest
  command held (zero-order hold) and publishes the state stamped with wall time; a command
  older than ``command_timeout`` stops the car, and its status says so.
- ``link``: a follower's commands come through its command link node (:mod:`fwds_sim.
  link_node`) on ``/<robot>/cmd_drive_delivered``, delayed, lost, duplicated, reordered or
  damaged; the car takes them by stamp (duplicates and overtaken ones rejected and counted).
  In lockstep (subscribing ``/<robot>/command_link_status`` too) step ``k`` is complete once
  the link's status stamped ``t_k`` is in with as many copies as it says it delivered; the
  car then applies the newest command taken, or stops (a zero command, "command timeout") if
  it is more than ``command_timeout`` old in whole steps, as the batch simulator does.

Run by hand: ``python -m fwds_sim.car_node --ros-args -p robot:=car1 -p steps:=100``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from fwds_kinematics.compiled.engine import Engine, stepper
from fwds_kinematics.integrate import CarStep
from fwds_kinematics.leader_input import NewestInput, stale_steps
from fwds_kinematics.state import DriveInput, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.clock import clock_ns
from fwds_sim.ros.gate import StartGate
from fwds_sim.ros.inputs import (
    RejectionCounter,
    StepCopies,
    check_input_stamp,
    check_realtime_stamp,
    refuse_not_newer,
    take_by_step,
)
from fwds_sim.ros.origin import GuardedNode
from fwds_sim.ros.params import (
    POSITIVE,
    Common,
    Parameters,
    Range,
    read_common,
    read_engine,
    read_robot,
)
from fwds_sim.ros.qos import DATA_QOS
from fwds_sim.ros.spin import run
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    Carried,
    LinkTopics,
    RunMode,
    joint_states_topic,
    link_topics,
    odom_topic,
)
from fwds_sim.wire.joint_states import joint_states_cdr
from fwds_sim.wire.odometry import odometry_cdr
from fwds_sim.wire.status import car_status_cdr, link_step
from fwds_sim.wire.time import NS_PER_S

MAX_REALTIME_STEP = 10
"""Realtime: at most this many periods are integrated at once (after a stall of the node)."""


@dataclass(frozen=True)
class CarConfig:
    """The car's parameters (docs/dds_stack.md, "Parameters")."""

    common: Common
    robot: RobotParams
    initial: Posture
    steps: int
    """Lockstep: states 0..steps are published."""
    command_timeout: float
    """Realtime (s): a command older than this stops the car."""
    status_period: float
    """Car status period (s; sim time in lockstep)."""
    linked: bool
    """The commands come through a command link node."""
    engine: Engine
    """Which step functions move the car (:func:`fwds_kinematics.compiled.engine.stepper`)."""

    @cached_property
    def link(self) -> LinkTopics:
        """The topics of the car's command link."""
        return link_topics(self.common.robot, Carried.COMMAND)

    @cached_property
    def command_topic(self) -> str:
        """Where the commands come from: the controller (or driver), or the command link."""
        return self.link.delivered if self.linked else self.link.sent

    @staticmethod
    def read(p: Parameters) -> CarConfig:
        """Declare, read and check the parameters (raises ConfigError)."""
        common = read_common(p)
        name = common.robot
        linked = p.flag("link", "the commands come through this car's command link node",
                        False)
        lockstep = common.mode is RunMode.LOCKSTEP
        common.check_topics(p, [odom_topic(name), joint_states_topic(name), DIAGNOSTICS_TOPIC],
                            link_topics(name, Carried.COMMAND).inputs(linked, common.mode))
        robot = read_robot(p)
        steer = robot.limits.max_steer
        initial = Posture.of(
            p.number("initial.x", "initial front point x (m)", 0.0),
            p.number("initial.y", "initial front point y (m)", 0.0),
            p.number("initial.theta", "initial heading (rad)", 0.0),
            p.number("initial.phi", "initial steering angle (rad), within limits.max_steer",
                     0.0, Range(-steer, steer)))
        steps = p.integer("steps", "lockstep: states 0..steps are published",
                          None if lockstep else 1, minimum=1)
        command_timeout = p.number("command_timeout", "a command older than this (s) stops "
                                   "the car (lockstep: over a command link only)", 0.5,
                                   POSITIVE)
        status_period = p.number("status_period", "car status period (s)", 0.1, POSITIVE)
        engine = read_engine(p)
        p.reject_unknown()
        return CarConfig(common, robot, initial, steps, command_timeout, status_period, linked,
                         engine)


class CarNode(GuardedNode):
    """A simulated car: one per robot. ``node_name`` and ``kwargs`` go to ``rclpy.Node``
    (e.g. ``context``, ``parameter_overrides``), so several cars can share a process."""

    def __init__(self, node_name: str = "car", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        # A refusal leaves the node to the process's exit (spin.run_nodes says why).
        self.config = CarConfig.read(Parameters(self))
        c = self.config
        robot = c.common.robot
        logger = self.get_logger()  # type: ignore[no-untyped-call]
        self._advance = stepper(c.engine, c.robot, notice=logger.warning).advance
        self._posture = c.initial
        self._held = DriveInput.of(0.0, 0.0)
        self._jammed = False
        self._saturated = False
        self._jam_events = 0
        self._wheel_angle = 0.0
        self._step = 0
        """Lockstep: the index k of the last state published."""
        self._states_published = 0
        self._status_every = max(1, round(c.status_period / c.common.dt))
        self._newest = NewestInput[msgs.CommandReading]()
        """The newest command taken, by stamp (ns; lockstep over a link: by step)."""
        self._copies = StepCopies[msgs.CommandReading | None]()
        """Lockstep over a link: the copies received, by step (None: refused)."""
        self._start_ns = 0
        self._since_ns = 0
        """Realtime: when the car started and last integrated (ns)."""
        self._timed_out = False
        self._rejections = RejectionCounter(self)
        outputs = c.common.output_qos
        self._odom_pub = self.create_publisher(Odometry, odom_topic(robot), outputs)
        self._joints_pub = self.create_publisher(JointState, joint_states_topic(robot),
                                                 outputs)
        self._status_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, outputs)
        self._origins = self.guard_inputs(c.common.sources, self._rejections, self._status_now)
        # Raw: the reader takes the contract's CDR in place (msgs.parse_cmd_drive).
        self._subs = [self._origins.subscribe(JointState, c.command_topic, self._on_command,
                                              c.common.input_qos, raw=True)]
        if c.linked and c.common.mode is RunMode.LOCKSTEP:
            self._subs.append(self._origins.subscribe(
                DiagnosticArray, c.link.status, self._on_link_status, DATA_QOS, raw=True))
        self._gate = StartGate(self, [self._odom_pub, self._joints_pub, self._status_pub],
                               self._subs, c.common, self._on_start)

    # --- start ------------------------------------------------------------------------------

    def _on_start(self, start: Header) -> None:
        c = self.config
        if c.common.mode is RunMode.LOCKSTEP:
            self._publish_state(0)
            self._publish_status(0)
            return
        self._start_ns = self._since_ns = self._now_ns()
        self._publish_state(self._since_ns)
        self._publish_status(self._since_ns)
        self.create_timer(c.common.period, self._tick)
        self.create_timer(c.status_period, lambda: self._publish_status(self._now_ns()))

    # --- commands ---------------------------------------------------------------------------

    def _on_command(self, msg: bytes) -> None:
        c = self.config
        lockstep = c.common.mode is RunMode.LOCKSTEP
        try:
            reading = msgs.parse_cmd_drive(msg, c.robot)
            if lockstep and not c.linked:
                self._check_lockstep_stamp(reading.stamp_ns)
            elif not lockstep:
                check_realtime_stamp(reading.stamp_ns, self._now_ns(), c.command_timeout)
                refuse_not_newer(self._newest.offer(reading.stamp_ns, reading), "command",
                                 reading.stamp_ns)
        except msgs.BadMessageError as error:
            self._rejections.reject(c.command_topic, error)
            if lockstep and c.linked:
                # One of the step's copies: the status with the step's counts comes later.
                self._advance_linked(self._copies.copy(None))
            else:
                self._status_now()
            return
        if lockstep and c.linked:
            self._advance_linked(self._copies.copy(reading))
        elif lockstep and self._step < c.steps:
            self._lockstep_advance(reading.command)

    def _status_now(self) -> None:
        """Publish the status at once (a rejection, a conflict), once started."""
        if self._gate.started:
            self._publish_status(self._stamp_now())

    def _on_link_status(self, raw: bytes) -> None:
        """Lockstep over a link: the count of the copies the link delivered at this step."""
        c = self.config
        try:
            stamp_ns, delivered = link_step(raw, c.link.status_name)
            check_input_stamp(stamp_ns, (self._step, self._lockstep_ns(self._step)),
                              self._now_ns, 0.0)
        except msgs.BadMessageError as error:
            self._rejections.reject(c.link.status, error)
            return
        self._advance_linked(self._copies.status(stamp_ns, delivered))

    def _advance_linked(self, steps: list[tuple[int, list[msgs.CommandReading | None]]]
                        ) -> None:
        """Lockstep over a link: for the step whose status and all the copies it counts are
        in, take them by stamp and advance under the newest, or stop if it is too old."""
        c = self.config
        for _, copies in steps:
            if self._step >= c.steps:
                return
            take_by_step(self._newest, copies, c.common.dt, "command", self._rejections,
                         c.command_topic)
            self._timed_out = self._newest.stale(self._step,
                                                 stale_steps(c.command_timeout, c.common.dt))
            newest = self._newest.value
            self._lockstep_advance(DriveInput.of(0.0, 0.0) if self._timed_out or newest is None
                                   else newest.command)

    def _check_lockstep_stamp(self, stamp_ns: int) -> None:
        wrong = msgs.RejectReason.WRONG_STAMP
        if not self._gate.started:
            raise msgs.BadMessageError(wrong, f"stamp {stamp_ns} ns before the start")
        expected = self._lockstep_ns(self._step)
        if stamp_ns != expected:
            raise msgs.BadMessageError(wrong, f"stamp {stamp_ns} ns, waiting for {expected} ns "
                                              f"(step {self._step})")

    def _lockstep_advance(self, command: DriveInput) -> None:
        dt = self.config.common.dt
        self._integrate(self._advance(self.config.robot, self._posture, command, dt), dt)
        self._step += 1
        stamp_ns = self._lockstep_ns(self._step)
        self._publish_state(stamp_ns)
        if self._step % self._status_every == 0:
            self._publish_status(stamp_ns)

    def _tick(self) -> None:
        """Realtime: integrate the wall time since the last tick under the held command."""
        c = self.config
        now_ns = self._now_ns()
        elapsed = min((now_ns - self._since_ns) / NS_PER_S, MAX_REALTIME_STEP * c.common.period)
        if elapsed <= 0.0:
            return
        # Before the first command the car waits at rest; it times out as if started by one.
        latest = self._newest.value
        issued_ns = latest.stamp_ns if latest is not None else self._start_ns
        timed_out = now_ns - issued_ns > c.command_timeout * NS_PER_S
        if timed_out != self._timed_out:
            self._timed_out = timed_out
            if timed_out:
                self.get_logger().warning(  # type: ignore[no-untyped-call]
                    f"no command newer than {c.command_timeout:g} s: stopped")
            self._publish_status(now_ns)
        command = (DriveInput.of(0.0, 0.0) if timed_out or latest is None
                   else latest.command)
        self._integrate(self._advance(c.robot, self._posture, command, elapsed), elapsed)
        self._since_ns = now_ns
        self._publish_state(now_ns)

    def _integrate(self, step: CarStep, dt: float) -> None:
        jammed = bool(step.jammed)
        self._jam_events += jammed and not self._jammed
        self._posture, self._held = step.posture, step.applied
        self._jammed, self._saturated = jammed, bool(step.saturated)
        self._wheel_angle += float(step.applied.nu) / self.config.robot.wheel_radius * dt

    # --- publishing -------------------------------------------------------------------------

    def _publish_state(self, stamp_ns: int) -> None:
        c = self.config
        state = msgs.CarState(self._posture, self._held, self._jammed, self._wheel_angle)
        self._odom_pub.publish(odometry_cdr(c.common.robot, c.robot, stamp_ns, state))
        self._joints_pub.publish(joint_states_cdr(c.robot, stamp_ns, state))
        self._states_published += 1

    def _publish_status(self, stamp_ns: int) -> None:
        status = msgs.CarStatus(self.config.common.robot, self._jammed, self._jam_events,
                                self._saturated, self._timed_out, self._rejections.counts(),
                                self._origins.conflicts(), self._states_published)
        self._status_pub.publish(car_status_cdr(stamp_ns, status))

    # --- time -------------------------------------------------------------------------------

    def _lockstep_ns(self, k: int) -> int:
        return msgs.nanoseconds(k * self.config.common.dt)

    def _now_ns(self) -> int:
        return clock_ns(self.get_clock())

    def _stamp_now(self) -> int:
        """The stamp of the car's present: its state's time in lockstep, wall time in realtime."""
        if self.config.common.mode is RunMode.LOCKSTEP:
            return self._lockstep_ns(self._step)
        return self._now_ns()


NODE_CLASS = CarNode
"""The node this module runs (a process hosting several nodes makes them by it)."""


def main(args: list[str] | None = None) -> None:
    """Console script ``car``."""
    raise SystemExit(run(CarNode, args))


if __name__ == "__main__":
    main()
