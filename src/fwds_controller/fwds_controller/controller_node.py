"""One follower's controller (docs/dds_stack.md): ``follower.start`` / ``follower.control``.

Publishes ``/<robot>/cmd_drive`` and, with each command, ``/<robot>/controller_state``
(:mod:`fwds_sim.wire.controller_state`); its status on ``/diagnostics`` at most 10 Hz, at once
on a change of mode, level, rejections or conflicts (:class:`fwds_sim.wire.status.
HealthThrottle`); subscribes ``/formation/leader_posture``, ``/<robot>/odom`` and
``/<robot>/joint_states``.

- lockstep: once the posture, odometry and joint states stamped ``t_k`` are in, it answers step
  ``k`` (``follower.start`` at k = 0; ``follower.control`` every ``control_every = control_dt /
  dt`` steps, the held command republished in between), stamped ``t_k``. Inputs with another
  stamp are rejected and counted.
- realtime: a timer at ``rate_hz`` answers the latest own state with the latest posture, with
  the law's step ``1 / rate_hz``. Postures are taken by stamp (:mod:`fwds_kinematics.
  leader_input`): one not newer than the newest taken is a duplicate or out of order, rejected
  and counted. No posture for ``stale_timeout`` (a QoS deadline event on the posture
  subscription, or the newest posture's stamp that old) is mode "stale input": the drive
  speed ``nu`` falls to 0 at ``max_decel`` and ``omega`` is 0; fresh postures resume tracking.
- ``link``: the postures come through the follower's link node (:mod:`fwds_sim.link_node`) on
  ``/<robot>/leader_posture``, delayed, lost, duplicated, reordered or damaged. In lockstep
  (subscribing ``/<robot>/link_status`` too) step ``k`` is complete once the link's status
  stamped ``t_k`` is in with as many copies as it says it delivered; the copies are taken by
  stamp as in realtime, no posture younger than ``stale_timeout`` is stale input (in whole
  steps, as the batch simulator counts it), and the answer is the batch simulator's.
- ``prediction_horizon`` > 0: the leader's posture is predicted forward by its age, at most
  that far (:mod:`fwds_kinematics.prediction`).
- guarded inputs (``sources``, :mod:`fwds_sim.ros.origin`): a posture from any publisher but
  the leader's driver is refused and counted; while the posture topic has such a publisher,
  the status reports the conflict and, with ``leader_conflict: hold`` (the default), the
  follower slows to a stop as on stale input (mode "leader conflict") until it is gone.

Run by hand: ``python -m fwds_controller.controller_node --ros-args --params-file FILE``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.event_handler import QoSRequestedDeadlineMissedInfo, SubscriptionEventCallbacks
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from fwds_controller.live import (
    GAINS_PREFIX,
    LiveFollows,
    LiveGains,
    LiveParameters,
    LiveSlot,
    Timeline,
    gain_columns,
    read_follows,
    read_laws,
    read_limits,
    read_slot,
    read_timeline,
    slot_columns,
)
from fwds_controller.neighbours import Heard, SafetyConfig, read_safety
from fwds_kinematics.chains import broadcast_motion
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine, stepper
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.controllers.mpc import BUDGET_SHARE
from fwds_kinematics.follower import ControllerSpec, FollowerMemory, FollowerReport, FollowerSpec
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.leader_input import NewestInput, slow_to_stop, stale_steps
from fwds_kinematics.reference import ReferenceKind
from fwds_kinematics.reshape import TransitionLimits
from fwds_kinematics.retune import gain_union
from fwds_kinematics.safety import Guard, Neighbour, Surroundings, guarded
from fwds_kinematics.state import DriveInput, Posture
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.clock import clock_ns
from fwds_sim.ros.gate import StartGate
from fwds_sim.ros.inputs import (
    RejectionCounter,
    StampPairing,
    StepCopies,
    check_input_stamp,
    refuse_not_newer,
    take_by_step,
)
from fwds_sim.ros.origin import GuardedNode
from fwds_sim.ros.params import (
    NON_NEGATIVE,
    POSITIVE,
    Common,
    Parameters,
    Range,
    read_common,
    read_engine,
    read_robot,
)
from fwds_sim.ros.qos import DATA_QOS, deadline_qos
from fwds_sim.ros.spin import run
from fwds_sim.wire.cmd_drive import cmd_drive_cdr
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    ROS_NAME,
    Carried,
    LinkTopics,
    Mode,
    RunMode,
    broadcast_topic,
    cmd_drive_topic,
    controller_state_topic,
    followed_topic,
    joint_states_topic,
    link_topics,
    odom_topic,
)
from fwds_sim.wire.controller_state import controller_state_cdr
from fwds_sim.wire.leader_posture import leader_posture_cdr
from fwds_sim.wire.origin import DEFAULT_CONFLICT_POLICY, ConflictPolicy
from fwds_sim.wire.status import HealthThrottle, controller_health, controller_status_cdr, link_step
from fwds_sim.wire.time import NS_PER_S

STEP_TOLERANCE = 1e-9
"""Lockstep: how close (relative) ``control_dt`` must be to a whole number of steps."""


@dataclass(frozen=True)
class _LinkStep:
    """A link status: its stamp (ns), and how many copies the link delivered at it."""

    stamp_ns: int
    delivered: int


Reading = msgs.PostureReading | msgs.OdomReading | msgs.JointReading | _LinkStep
_NAN_POSTURE = Posture.of(math.nan, math.nan, math.nan, math.nan)


def _read_controller(p: Parameters) -> tuple[ControllerSpec, tuple[ControllerName, ...]]:
    """``controller``, ``reference`` (default: the law's) and its ``gains.<name>``; with
    ``laws`` (the laws it may switch among), ``controller`` is writable and every gain of
    those laws is declared (:func:`fwds_kinematics.retune.gain_union`)."""
    names = [n.value for n in ControllerName]
    listed = p.strings("laws", "the laws it may switch to while running (absent: none)", ())
    if any(law not in names for law in listed):
        raise p.error("laws", "controller names: " + ", ".join(names), list(listed))
    laws = tuple(ControllerName(law) for law in listed)
    name = ControllerName(p.string("controller", "tracking law" + (
        "; may be set while running, to one of laws" if laws else ""),
        choices=listed or names, live=bool(laws)))
    law = LAWS[name]
    reference = ReferenceKind(p.string(
        "reference", "reference the law tracks: feasible (virtual trailer) or eq11",
        law.default_reference.value, choices=[kind.value for kind in ReferenceKind]))
    own = law.gains_type()
    defaults = gain_union(ControllerSpec(name, own, reference), laws)
    values = {gain: p.number(f"{GAINS_PREFIX}{gain}", "gain " + gain + "; may be set while "
                             "running", default, POSITIVE, live=True)
              for gain, default in defaults.items()}
    gains = law.gains_type(**{f.name: values[f.name] for f in dataclasses.fields(own)})
    return ControllerSpec(name, gains, reference), laws


@dataclass(frozen=True)
class ControllerConfig:
    """The follower controller's parameters (docs/dds_stack.md, "Parameters")."""

    common: Common
    spec: FollowerSpec
    leader: str
    wheelbases: dict[str, float]
    """The robots it may follow (``followable``), with their wheelbases (m)."""
    broadcast: bool
    """Some follower follows this one: it broadcasts its posture with each answer."""
    control_every: int
    """Lockstep: the law runs every this many steps (``control_dt / dt``)."""
    divergence_distance: float
    stale_timeout: float
    max_decel: float
    linked: bool
    """The postures come through a link node."""
    prediction_horizon: float
    """How far (s) the leader's posture is predicted forward by its age (0: not at all)."""
    transition: TransitionLimits
    """How fast the slot moves to a new value."""
    timeline: Timeline
    """The scenario's timeline of this follower's slot and gains, as parameter sets."""
    live: dict[str, Range | tuple[str, ...]]
    """The parameters that may be set while it runs, with their ranges (or choices)."""
    leader_conflict: ConflictPolicy = DEFAULT_CONFLICT_POLICY
    """What the follower does while its posture topic has a publisher it does not trust."""
    engine: Engine = DEFAULT_ENGINE
    """Which step functions run the law (:func:`fwds_kinematics.compiled.engine.stepper`)."""
    safety: SafetyConfig | None = None
    """The safety filter's settings and the robots it keeps clear of (None: no filter)."""

    @cached_property
    def link(self) -> LinkTopics:
        """The topics of the follower's posture link (from the robot it follows first)."""
        return link_topics(self.common.robot, Carried.POSTURE,
                           followed_topic(self.spec.follows or self.leader, self.leader))

    @cached_property
    def posture_topics(self) -> dict[str, str]:
        """Where the followed robots' postures come from, and whose each is: their
        broadcasts, or the follower's link."""
        if self.linked:
            return {self.link.delivered: self.spec.follows or self.leader}
        return {followed_topic(robot, self.leader): robot for robot in self.wheelbases}

    def posture_topic(self, robot: str) -> str:
        """Where the postures of ``robot`` come from (:attr:`posture_topics`)."""
        return self.link.delivered if self.linked else followed_topic(robot, self.leader)

    @cached_property
    def control_dt(self) -> float:
        """The law's step (s): ``control_every * dt`` in lockstep, ``1 / rate_hz`` in
        realtime."""
        if self.common.mode is RunMode.LOCKSTEP:
            return self.control_every * self.common.dt
        return self.common.period

    @staticmethod
    def read(p: Parameters) -> ControllerConfig:
        """Declare, read and check the parameters (raises ConfigError)."""
        common = read_common(p)
        name = common.robot
        linked = p.flag("link", "the followed robot's postures come through this follower's "
                        "link node", False)
        leader = p.string("leader", "the leader's name", pattern=ROS_NAME,
                          allowed="a robot name other than this one's")
        if leader == common.robot:
            raise p.error("leader", "a robot name other than this one's", leader)
        follows, wheelbases, follows_timeline = read_follows(p, name)
        if linked and len(wheelbases) > 1:
            raise p.error("followable", "one robot over a link (a link node carries one "
                          "robot's broadcast)", list(wheelbases))
        broadcast = p.flag("broadcast", "some follower follows this one, or the others' safety "
                           "filters keep clear of it: broadcast the posture with each answer",
                           False)
        safety = read_safety(p, leader)
        neighbours = [] if safety is None else [followed_topic(r, leader)
                                                for r in safety.robots]
        postures = (link_topics(name, Carried.POSTURE, followed_topic(follows, leader)).inputs(
            True, common.mode) if linked else [followed_topic(r, leader) for r in wheelbases])
        postures = list(dict.fromkeys([*postures, *neighbours]))
        common.check_topics(p, [cmd_drive_topic(name), controller_state_topic(name),
                                DIAGNOSTICS_TOPIC,
                                *([broadcast_topic(name)] if broadcast else [])],
                            [*postures, odom_topic(name), joint_states_topic(name)])
        robot = read_robot(p)
        slot = read_slot(p)
        limits = read_limits(p, robot.limits.max_speed, float(slot.distance))
        controller, laws = _read_controller(p)
        retunes = read_timeline(p, "retune.steps", gain_columns(controller, laws))
        timeline = (*read_timeline(p, "events.steps", slot_columns()), *retunes,
                    *read_laws(p, laws, retunes), *follows_timeline)
        control_dt = p.number("control_dt", "lockstep: the law's period (s), a whole number "
                              "of dt (realtime: 1 / rate_hz is used)", common.dt, POSITIVE)
        ratio = control_dt / common.dt
        control_every = max(1, round(ratio))
        if common.mode is RunMode.LOCKSTEP and abs(ratio - control_every) > (
                STEP_TOLERANCE * ratio):
            raise p.error("control_dt", f"a whole number of dt = {common.dt:g} s", control_dt)
        divergence = p.number("divergence_distance", "position error (m) past which the "
                              "follower stops for good", 50.0, POSITIVE, infinite=True)
        stale_timeout = p.number("stale_timeout", "realtime: no leader posture for this "
                                 "long (s) means stale input", 0.5, POSITIVE)
        max_decel = p.number("max_decel", "deceleration (m/s^2) of a stop on stale input",
                             robot.limits.max_speed, POSITIVE)
        horizon = p.number("prediction_horizon", "longest prediction of the leader's posture "
                           "by its age (s; 0: none)", 0.0, NON_NEGATIVE)
        conflict = ConflictPolicy(p.string(
            "leader_conflict", "while the posture topic has an untrusted publisher: hold "
            "(slow to a stop) or ignore (keep following the leader)",
            DEFAULT_CONFLICT_POLICY.value, choices=[c.value for c in ConflictPolicy]))
        engine = read_engine(p)
        p.reject_unknown()
        return ControllerConfig(common, FollowerSpec(common.robot, robot, slot, controller,
                                                     follows),
                                leader, wheelbases, broadcast, control_every, divergence,
                                stale_timeout, max_decel, linked, horizon, limits, timeline,
                                p.live, conflict, engine, safety)


@dataclass(frozen=True)
class _Inputs:
    """One answer's inputs: the leader's posture (lockstep over a link: the copies due this
    step are taken first, so it is None here) and the own car's state, with its stamp."""

    stamp_ns: int
    leader: msgs.PostureReading | None
    posture: Posture


class FollowerControllerNode(GuardedNode):
    """A follower's controller: one per follower. ``node_name`` and ``kwargs`` go to
    ``rclpy.Node``."""

    def __init__(self, node_name: str = "follower_controller", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        # A refusal leaves the node to the process's exit (spin.run_nodes says why).
        self.config = ControllerConfig.read(Parameters(self))
        c = self.config
        robot = c.common.robot
        self._lockstep = c.common.mode is RunMode.LOCKSTEP
        logger = self.get_logger()  # type: ignore[no-untyped-call]
        self._steps = stepper(c.engine, c.spec.robot, c.spec.controller, notice=logger.warning)
        self._start_ns: int | None = None
        """Realtime: when the run started (the step of a slot change counts from it)."""
        self._live = LiveParameters(self, c.live, c.timeline)
        self._slot = LiveSlot(self, c.spec.slot, c.transition, c.common.dt, self._step_now)
        self._gains = LiveGains(self, c.spec.controller)
        self._follows = LiveFollows(self, c.spec.follows or c.leader, c.timeline,
                                    self._step_now)
        self._rejections = RejectionCounter(self)
        self._step = 0
        """Lockstep: the step k the controller waits for."""
        self._pairing = StampPairing[Reading](("link" if c.linked else "posture", "odom",
                                               "joints"))
        self._own = StampPairing[Reading](("odom", "joints"))
        self._held_inputs: _Inputs | None = None
        """Lockstep: a complete step that came before the start."""
        self._copies = StepCopies[msgs.PostureReading | None]()
        """Lockstep over a link: the copies received, by step (None: refused)."""
        self._own_posture: Posture | None = None
        """Lockstep over a link: the own car's posture of the step the link's status counts."""
        self._leader = NewestInput[msgs.PostureReading]()
        """The newest posture taken, by stamp (ns; lockstep over a link: by step)."""
        self._state: tuple[int, Posture] | None = None
        """Realtime: the latest posture of the own car (with its stamp)."""
        self._answered = _NAN_POSTURE
        """The own car's posture the last command answered (the status reports it)."""
        self._posture_age = math.nan
        """The age (s) of the newest posture at the last answer (its status says it)."""
        self._deadline_missed = False
        self._memory: FollowerMemory | None = None
        self._report: FollowerReport | None = None
        self._command = DriveInput.of(0.0, 0.0)
        """The controller's command (held between control steps), before the safety filter."""
        self._heard = None if c.safety is None else Heard(c.safety)
        """The other robots' broadcasts the safety filter keeps clear of."""
        self._guard = Guard()
        self._waiting: _Inputs | None = None
        """Lockstep with the filter: a step waiting for the others' broadcasts of the one
        before."""
        self._wheel_angle = 0.0
        """The own drive wheel's angle (rad) in the newest joint states (its broadcast's)."""
        # Until its first answer the follower has no leader posture: it is on stale input (a
        # status sent before it, on a rejection or a conflict, says so, as the batch run's do).
        self._last_mode: str = Mode.STALE_INPUT

        outputs = c.common.output_qos
        self._cmd_pub = self.create_publisher(JointState, cmd_drive_topic(robot), outputs)
        self._state_pub = self.create_publisher(JointState, controller_state_topic(robot),
                                                outputs)
        self._status_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, outputs)
        # The leader posture's QoS: in realtime, the deadline its followers request.
        broadcast_qos = outputs if self._lockstep else deadline_qos(c.stale_timeout,
                                                                    c.common.output_spec)
        self._broadcast_pub = (self.create_publisher(JointState, broadcast_topic(robot),
                                                     broadcast_qos) if c.broadcast else None)
        self._health = HealthThrottle()
        inputs = c.common.input_qos
        posture_qos = inputs if self._lockstep else deadline_qos(c.stale_timeout,
                                                                 c.common.input_spec)
        events = None if self._lockstep else SubscriptionEventCallbacks(
            deadline=self._on_deadline_missed)
        self._origins = self.guard_inputs(c.common.sources, self._rejections, self._status_now)
        subscribe = self._origins.subscribe
        # The others' broadcasts the filter reads that are not a posture topic already.
        heard = {} if c.safety is None else {
            followed_topic(r, c.leader): r for r in c.safety.robots
            if c.linked or followed_topic(r, c.leader) not in c.posture_topics}
        self._subs = [
            # Raw: the readers take the contract's CDR in place (msgs.parse_*).
            *(subscribe(JointState, topic, functools.partial(self._on_posture, robot=followed),
                        posture_qos, raw=True, event_callbacks=events)
              for topic, followed in c.posture_topics.items()),
            *(subscribe(JointState, topic, functools.partial(self._on_heard, robot=other),
                        inputs, raw=True) for topic, other in heard.items()),
            subscribe(Odometry, odom_topic(robot), self._on_odom, inputs, raw=True),
            subscribe(JointState, joint_states_topic(robot), self._on_joints, inputs,
                      raw=True),
        ]
        if c.linked and self._lockstep:
            self._subs.append(subscribe(DiagnosticArray, c.link.status, self._on_link_status,
                                        DATA_QOS, raw=True))
        publishers = [self._cmd_pub, self._state_pub, self._status_pub]
        if self._broadcast_pub is not None:
            publishers.append(self._broadcast_pub)
        self._gate = StartGate(self, publishers, self._subs, c.common, self._on_start)

    # --- inputs ------------------------------------------------------------------------------

    def _on_posture(self, msg: bytes, robot: str) -> None:
        c = self.config
        if self._lockstep and c.linked:
            self._take_copy(msg)
            return
        topic = c.posture_topic(robot)
        if c.safety is None or robot not in c.safety.robots:
            self._take(topic, "posture", functools.partial(
                msgs.parse_leader_posture, msg, c.wheelbases[robot]), robot)
            return
        # The filter's input too: read once (a bad one refused and counted once).
        heard = self._hear(msg, robot)
        if heard is not None:
            self._take(topic, "posture", functools.partial(_read, heard), robot)

    def _on_heard(self, msg: bytes, robot: str) -> None:
        self._hear(msg, robot)

    def _hear(self, msg: bytes, robot: str) -> msgs.PostureReading | None:
        """Another robot's broadcast, for the safety filter (a step waiting for it may go):
        its reading, or None when it is refused."""
        c = self.config
        assert c.safety is not None and self._heard is not None
        try:
            reading = msgs.parse_leader_posture(msg, c.safety.robots[robot][0])
        except msgs.BadMessageError as error:
            self._rejections.reject(followed_topic(robot, c.leader), error)
            self._status_now()
            return None
        self._heard.hear(robot, reading.stamp_ns, reading.motion)
        if self._waiting is not None and self._heard.complete(self._step_ns(self._step - 1)):
            self._lockstep_answer(self._waiting)
        return reading

    def _on_odom(self, msg: bytes) -> None:
        robot = self.config.common.robot
        self._take(odom_topic(robot), "odom", lambda: msgs.parse_odometry(msg, robot))

    def _on_joints(self, msg: bytes) -> None:
        self._take(joint_states_topic(self.config.common.robot), "joints",
                   lambda: msgs.parse_joint_states(msg, self.config.spec.robot.model))

    def _on_link_status(self, raw: bytes) -> None:
        link = self.config.link
        self._take(link.status, "link", lambda: _LinkStep(*link_step(raw, link.status_name)))

    def _take(self, topic: str, key: str, parse: Callable[[], Reading],
              source: str | None = None) -> None:
        """Take a reading of ``topic`` as input ``key`` (a posture from robot ``source``:
        only if the follower follows it at the reading's step)."""
        try:
            reading = parse()
            stamp_ns = reading.stamp_ns
            if source is not None and source != self._follows.at(self._step_at(stamp_ns)):
                return
            self._check_stamp(stamp_ns)
            if not self._lockstep and isinstance(reading, msgs.PostureReading):
                refuse_not_newer(self._leader.offer(stamp_ns, reading), "leader posture",
                                 stamp_ns)
        except msgs.BadMessageError as error:
            self._rejections.reject(topic, error)
            self._status_now()
            return
        if isinstance(reading, msgs.JointReading):
            self._wheel_angle = reading.wheel_angle
        if self._lockstep:
            inputs = self._pairing.put(key, stamp_ns, reading)
            if inputs is not None:
                self._step_complete(stamp_ns, inputs)
        elif isinstance(reading, msgs.PostureReading):
            self._deadline_missed = False
        else:
            own = self._own.put(key, stamp_ns, reading)
            if own is not None:
                self._state = (stamp_ns, _car_posture(own))

    def _status_now(self) -> None:
        """Publish the status on a rejection or a conflict (a change of health: at once),
        once started: with the last answer's stamp (lockstep) or the wall time (realtime)."""
        if self._gate.started:
            stamp_ns = (self._step_ns(max(self._step - 1, 0)) if self._lockstep
                        else clock_ns(self.get_clock()))
            self._publish_status(stamp_ns, self._status(self._last_mode))

    def _take_copy(self, msg: bytes) -> None:
        """Lockstep over a link: hold a copy for the step it came in; a damaged one counts
        (as rejected) among the step's copies. Its status comes with the step's answer."""
        copy: msgs.PostureReading | None = None
        try:
            copy = msgs.parse_leader_posture(msg, self.config.wheelbases[self._followed()])
        except msgs.BadMessageError as error:
            self._rejections.reject(self.config.link.delivered, error)
        for stamp_ns, copies in self._copies.copy(copy):
            self._answer_linked(stamp_ns, copies)

    def _check_stamp(self, stamp_ns: int) -> None:
        expected = (self._step, self._step_ns(self._step)) if self._lockstep else None
        check_input_stamp(stamp_ns, expected, lambda: clock_ns(self.get_clock()),
                          self.config.stale_timeout)

    def _on_deadline_missed(self, info: QoSRequestedDeadlineMissedInfo) -> None:
        if not self._deadline_missed:
            self.get_logger().warning(  # type: ignore[no-untyped-call]
                f"no leader posture for {self.config.stale_timeout:g} s (deadline missed "
                f"{info.total_count} times): stale input")
        self._deadline_missed = True

    # --- answering ---------------------------------------------------------------------------

    def _on_start(self, start: Header) -> None:
        if not self._lockstep:
            self._start_ns = clock_ns(self.get_clock())
            self.create_timer(self.config.common.period, self._tick)
        elif self._held_inputs is not None:
            self._lockstep_answer(self._held_inputs)

    def _step_complete(self, stamp_ns: int, readings: dict[str, Reading]) -> None:
        if not self.config.linked:
            self._lockstep_answer(_inputs(stamp_ns, readings))
            return
        link = readings["link"]
        assert isinstance(link, _LinkStep)
        self._own_posture = _car_posture(readings)
        for step_ns, copies in self._copies.status(stamp_ns, link.delivered):
            self._answer_linked(step_ns, copies)

    def _answer_linked(self, stamp_ns: int, copies: list[msgs.PostureReading | None]) -> None:
        """Lockstep over a link: step k's link status and all the copies it counts are in:
        take the copies by stamp and answer."""
        c = self.config
        assert self._own_posture is not None  # the status is counted once the step is paired
        take_by_step(self._leader, copies, c.common.dt, "leader posture", self._rejections,
                     c.link.delivered)
        self._lockstep_answer(_Inputs(stamp_ns, None, self._own_posture))

    def _lockstep_answer(self, inputs: _Inputs) -> None:
        if not self._gate.started:
            self._held_inputs = inputs
            return
        self._held_inputs = None
        c = self.config
        if (self._heard is not None and self._step > 0
                and not self._heard.complete(self._step_ns(self._step - 1))):
            self._waiting = inputs
            return
        self._waiting = None
        self._live.apply_due(self._step)
        stale, age = False, 0.0  # without a link, step k answers the posture stamped t_k
        held = self._held()
        around = self._surroundings([] if self._heard is None or self._step == 0
                                    else self._heard.of_step(self._step_ns(self._step - 1),
                                                             c.common.dt))
        if inputs.leader is None:  # over a link
            stale = self._leader.stale(self._step, stale_steps(c.stale_timeout, c.common.dt))
            steps = self._leader.age_ns(self._step)
            age = math.nan if steps is None else steps * c.common.dt
            if self._step % c.control_every == 0:
                self._answer_newest(inputs.posture, stale or held, age, around)
        elif self._step % c.control_every == 0:
            if held:
                self._command = slow_to_stop(self._command, c.max_decel, c.control_dt)
            else:
                self._control(inputs.leader.motion, inputs.posture, around)
        sent = self._filtered(inputs.posture, around)
        # What the car's own limits will do to the (possibly held) command over its step.
        car_cut = bool(self._steps.saturate(sent, inputs.posture.phi,
                                            c.spec.robot.limits, c.common.dt).saturated)
        self._answered = inputs.posture
        self._publish(inputs.stamp_ns, self._mode(stale, held), car_cut, age, sent)
        self._step += 1

    def _tick(self) -> None:
        """Realtime: answer the latest own state with the latest posture, or slow to a stop."""
        if self._state is None:
            return
        c = self.config
        stamp_ns, posture = self._state
        self._live.apply_due(self._step_now())
        now_ns = clock_ns(self.get_clock())
        stale = self._deadline_missed or self._leader.stale(now_ns,
                                                            round(c.stale_timeout * NS_PER_S))
        age_ns = self._leader.age_ns(now_ns)
        age = math.nan if age_ns is None else age_ns / NS_PER_S
        held = self._held()
        around = self._surroundings([] if self._heard is None else self._heard.newest_at(
            now_ns, c.common.dt, c.stale_timeout))
        self._answer_newest(posture, stale or held, age, around)
        sent = self._filtered(posture, around)
        car_cut = bool(self._steps.saturate(sent, posture.phi, c.spec.robot.limits,
                                            c.common.period).saturated)
        self._answered = posture
        self._publish(stamp_ns, self._mode(stale, held), car_cut, age, sent)

    def _answer_newest(self, posture: Posture, stale: bool, age: float,
                       around: Surroundings | None) -> None:
        """Track the newest posture taken, predicted forward by its ``age`` (s; nan: there
        is none), or slow to a stop if there is none or it is stale."""
        c = self.config
        leader = self._leader.value
        if leader is None or stale:
            self._command = slow_to_stop(self._command, c.max_decel, c.control_dt)
            return
        self._control(self._steps.predict(leader.motion, min(age, c.prediction_horizon),
                                          c.common.dt),
                      posture, around)

    def _surroundings(self, neighbours: list[Neighbour]) -> Surroundings | None:
        """What the filter and the planner keep clear of this step (None: no filter)."""
        safety = self.config.safety
        if safety is None:
            return None
        return Surroundings(safety.spec, tuple(neighbours), safety.obstacles)

    def _filtered(self, posture: Posture, around: Surroundings | None) -> DriveInput:
        """The command the car gets: the controller's through the safety filter, if on."""
        c = self.config
        if c.safety is None or around is None:
            return self._command
        dt = c.common.dt if self._lockstep else c.common.period
        done, self._guard = guarded(self._guard, c.safety.spec, c.spec.robot, posture,
                                    self._command, around.neighbours, around.obstacles, dt,
                                    c.safety.later)
        return done.command

    def _control(self, motion: LeaderMotion, posture: Posture,
                 around: Surroundings | None) -> None:
        c = self.config
        spec = dataclasses.replace(c.spec, slot=self._slot.at(self._step_now()),
                                   controller=self._gains.controller)
        if self._memory is None:
            self._memory = self._steps.start(spec, motion, posture)
        # In realtime a solve may take only part of the period; in lockstep, all it needs
        # (its iteration count), as in batch.
        budget = None if self._lockstep else BUDGET_SHARE * c.common.period
        self._command, self._memory, self._report = self._steps.control(
            spec, self._memory, motion, posture, c.control_dt, c.divergence_distance, around,
            budget)

    def _step_now(self) -> int:
        """The step the controller is at: lockstep, the one it answers; realtime, the wall
        time since the start in steps (0 before it)."""
        if self._lockstep:
            return self._step
        if self._start_ns is None:
            return 0
        return round((clock_ns(self.get_clock()) - self._start_ns)
                     / (self.config.common.dt * NS_PER_S))

    def _step_at(self, stamp_ns: int) -> int:
        """The step of an input stamped ``stamp_ns``: lockstep, its stamp's; realtime, now."""
        if self._lockstep:
            return round(stamp_ns / (self.config.common.dt * NS_PER_S))
        return self._step_now()

    def _followed(self) -> str:
        """The robot followed at the step the controller is at."""
        return self._follows.at(self._step_now())

    def _held(self) -> bool:
        """Whether to hold still: the leader's posture topic has a publisher the follower
        does not trust (itself, or its link node upstream), and the policy says hold."""
        return (self.config.leader_conflict is ConflictPolicy.HOLD
                and bool(self._origins.conflicts(self.config.posture_topic(self._followed()))))

    def _mode(self, stale: bool, held: bool) -> str:
        if self._memory is not None and bool(self._memory.diverged):
            return Mode.STOPPED
        if held or stale:
            return Mode.LEADER_CONFLICT if held else Mode.STALE_INPUT
        safety = self.config.safety
        if safety is not None and self._guard.hold(safety.spec):
            return (Mode.DEADLOCK if self._guard.deadlock(safety.spec, self.config.spec.robot)
                    else Mode.SEPARATION_HOLD)
        return Mode.TRACKING

    # --- publishing ---------------------------------------------------------------------------

    def _publish(self, stamp_ns: int, mode: str, car_cut: bool, posture_age: float,
                 sent: DriveInput) -> None:
        if mode != self._last_mode:
            self.get_logger().info(  # type: ignore[no-untyped-call]
                f"mode: {mode}")
        self._last_mode = mode
        robot = self.config.spec.robot
        self._cmd_pub.publish(cmd_drive_cdr(robot, stamp_ns, sent))
        if self._broadcast_pub is not None:
            self._broadcast_pub.publish(leader_posture_cdr(
                robot, stamp_ns, broadcast_motion(robot, self._answered, sent), sent,
                self._wheel_angle))
        self._posture_age = posture_age
        status = self._status(mode, car_cut)
        self._state_pub.publish(controller_state_cdr(stamp_ns, status))
        self._publish_status(stamp_ns, status)
        if self._report is not None:
            # The next sample reuses this step's report without solving again.
            self._report = self._report.reused()

    def _status(self, mode: str, car_cut: bool = False) -> msgs.ControllerStatus:
        robot, report, memory = self.config.common.robot, self._report, self._memory
        slot = self._slot.at(self._step_now())
        settings = ((float(slot.distance), float(slot.bearing)),
                    self._gains.controller.name.value, self._followed())
        if report is None or memory is None:
            # No leader posture yet: nothing to measure the errors against.
            return msgs.ControllerStatus(robot, math.nan, math.nan, _NAN_POSTURE,
                                         self._answered, mode, 0, car_cut, False, False,
                                         False, False, self._rejections.counts(),
                                         self._posture_age, self._origins.conflicts(),
                                         *settings)
        status = msgs.ControllerStatus.of(robot, report, memory, self._answered, mode,
                                          bool(report.saturated) or car_cut,
                                          self._rejections.counts(), self._posture_age,
                                          self._origins.conflicts(), settings)
        safety, last = self.config.safety, self._guard.last
        if safety is not None and last is not None and self._guard.hold(safety.spec):
            return dataclasses.replace(status, yields_to=last.binding)
        return status

    def _publish_status(self, stamp_ns: int, status: msgs.ControllerStatus) -> None:
        if self._health.due(stamp_ns, controller_health(status)):
            self._status_pub.publish(controller_status_cdr(stamp_ns, status))

    def _step_ns(self, k: int) -> int:
        return msgs.nanoseconds(k * self.config.common.dt)


def _read(reading: Reading) -> Reading:
    """A reading already made (for :meth:`FollowerControllerNode._take`)."""
    return reading


def _car_posture(readings: dict[str, Reading]) -> Posture:
    odom, joints = readings["odom"], readings["joints"]
    assert isinstance(odom, msgs.OdomReading) and isinstance(joints, msgs.JointReading)
    return msgs.car_posture(odom, joints)


def _inputs(stamp_ns: int, readings: dict[str, Reading]) -> _Inputs:
    leader = readings["posture"]
    assert isinstance(leader, msgs.PostureReading)
    return _Inputs(stamp_ns, leader, _car_posture(readings))


NODE_CLASS = FollowerControllerNode
"""The node this module runs (a process hosting several nodes makes them by it)."""


def main(args: list[str] | None = None) -> None:
    """Console script ``follower_controller``."""
    raise SystemExit(run(FollowerControllerNode, args))


if __name__ == "__main__":
    main()
