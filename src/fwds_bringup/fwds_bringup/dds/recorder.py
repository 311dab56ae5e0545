"""The orchestrator's own node: records the run, opens the start gate, keeps lockstep time.

Recording: one raw subscription per topic of the run (:func:`fwds_bringup.launch.graph.topics`);
each message's CDR bytes go to DIR/bag as they arrive (rosbag2 version 9, MCAP, no
compression; the scenario in ``custom_data`` under the keys of
:mod:`fwds_bringup.bag.format`),
with the QoS its publishers offer. The bag's log time is

- realtime: the receive time (ns since the epoch), so command latency can be read off the bag;
- lockstep: the message's own sim-time stamp (header, clock, or first marker's; the current
  step's for messages without one), so the same scenario gives the same messages at the same
  log times whatever DDS does (only messages sharing a log time may come in another order),
  and the log times equal a batch bag's. A copy a link delivered carries the stamp of the
  posture it copies: it is logged at the step it was delivered in, which the link's status of
  that step says (:class:`fwds_sim.ros.inputs.StepCopies`).

Start gate (docs/dds_stack.md): wait for every node's name on ``/fwds/ready``, then publish
``/fwds/start``. Lockstep: publish ``/clock`` = t_k once every car's odometry of step k is
in, and end when every robot's command answering step ``steps`` is. Realtime: end once
``duration`` of wall time has passed since the start.

Everything runs in the calling thread (:func:`record`): rclpy's EventsExecutor is spun in
short slices, between which children, signals, stalls and progress are checked. The bag is
closed on every way out, so a run cut short leaves a readable bag of all it received.

The recording itself, without the gate or the clock, is
:class:`~fwds_bringup.dds.bag_recorder.BagRecorder`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header, String

from fwds_bringup.bag.keys import NETWORK_KEY, SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_bringup.dds.bag_recorder import SLICE, BagRecorder, Every, receive_time
from fwds_bringup.dds.errors import RunFailedError
from fwds_bringup.dds.lockstep import Lockstep, step_stamp
from fwds_bringup.dds.session import StopRequest
from fwds_bringup.launch.graph import Topic
from fwds_bringup.live.server import LiveServer
from fwds_sim.ros.inputs import StepCopies
from fwds_sim.ros.qos import PROFILES
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    READY_TOPIC,
    START_TOPIC,
    Carried,
    LinkTopics,
    RunMode,
    cmd_drive_topic,
    link_topics,
    odom_topic,
)
from fwds_sim.wire.errors import BadMessageError
from fwds_sim.wire.qos import QosKind
from fwds_sim.wire.status import link_step
from fwds_sim.wire.time import NS_PER_S, first_stamp_ns

GATE_TIMEOUT = 60.0
"""Wall time (s) without progress at the start gate (no node newly ready, nothing received)
after which the run has failed; starting a dozen nodes takes about 5 s here."""


STALL_TIMEOUT = 20.0
"""Wall time (s) without any message, once started, after which the run has failed."""






CHECK_PERIOD = 0.05
"""Shortest time (s) between two looks at the children, for a stall and at the progress line.
Each slice handles one arrival; a ``waitpid`` per child per arrival cost the recorder, the
run's busiest process, about a seventh of its time."""


@dataclass(frozen=True)
class RecordPlan:
    """What the recorder needs to know about a run."""

    mode: RunMode
    topics: tuple[Topic, ...]
    nodes: tuple[str, ...]
    """Node names expected on ``/fwds/ready``."""
    publishers: Mapping[str, int]
    """Publishers each data topic has: the recorder's subscriptions must have matched them all
    before the start (a reader drops what a writer it has not matched yet sends)."""
    clock_subscribers: int
    """Lockstep: subscriptions the recorder's ``/clock`` must have matched before the start."""
    robots: tuple[str, ...]
    dt: float
    """Integration step (s)."""
    steps: int
    duration: float
    """Run length (s): ``steps * dt`` in lockstep, wall time in realtime."""
    scenario_name: str
    scenario_text: str
    links: tuple[str, ...] = ()
    """The followers with a posture link node."""
    command_links: tuple[str, ...] = ()
    """The followers with a command link node."""
    network: str = ""
    """A host run's network (YAML), for the bag's metadata; empty on one host."""
    publisher_nodes: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Per topic, the nodes of the run that publish it: the recorder notes every publisher
    it sees, and whether it is one of these (docs/security.md)."""
    sources: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """The topics whose trusted publishers alone count for the clock and the end (lockstep),
    with those publishers: another's messages are recorded, and do not count."""


def _link_topics(plan: RecordPlan) -> list[LinkTopics]:
    """Each link node's topics."""
    return ([link_topics(f, Carried.POSTURE) for f in plan.links]
            + [link_topics(f, Carried.COMMAND) for f in plan.command_links])


@dataclass(frozen=True)
class Recording:
    """What a recording left: the bag and how far it got."""

    bag: Path
    messages: int
    sim_time: float
    """Run time (s) reached: the last clock in lockstep, wall time since start in realtime."""
    interrupted_by: int | None
    """The signal that stopped the run early, if one did."""
    gate_seconds: float
    """Wall time (s) from the recorder's start to the run's start (every node ready)."""
    run_seconds: float
    """Wall time (s) from the run's start to its end (or to the stop)."""


class Recorder:
    """The run's recorder node and its bag: a :class:`BagRecorder` of every topic of the run
    that also runs the start gate and (lockstep) the clock. Use as a context manager: leaving
    it closes the bag."""

    def __init__(self, plan: RecordPlan, bag: Path, domain_id: int,
                 live: LiveServer | None = None) -> None:
        self.plan = plan
        self._live = live
        self.bag = bag
        self.started_at: float | None = None
        """Monotonic time of the start (s), once the gate opened."""
        self.lockstep = Lockstep(plan.robots, plan.dt, plan.steps)
        self._ready: set[str] = set()
        self._sim_ns = 0
        self._realtime = plan.mode is RunMode.REALTIME
        self._halted = False
        self._robot_of_odom = {odom_topic(r): r for r in plan.robots}
        self._robot_of_cmd = {cmd_drive_topic(r): r for r in plan.robots}
        # Delivered topic -> (its status's name, copies); status topic -> its delivered topic.
        self._copies_of = {t.delivered: (t.status_name, StepCopies[bytes]())
                           for t in _link_topics(plan)}
        self._link_of_status = {t.status: t.delivered for t in _link_topics(plan)}
        self._topic_of = {t.name: t for t in plan.topics}
        self._recorder = BagRecorder(
            plan.topics, bag, domain_id,
            custom_data={SCENARIO_KEY: plan.scenario_text, SCENARIO_NAME_KEY: plan.scenario_name,
                         **({NETWORK_KEY: plan.network} if plan.network else {})},
            log_time=receive_time if self._realtime else self._sim_log_time,
            on_message=self._on_message, publishers=plan.publishers,
            expected_publishers=plan.publisher_nodes, trusted=plan.sources,
            foreign_log_time=receive_time if self._realtime else self._stamp_log_time,
            tee=None if live is None else live.log)
        try:
            node = self._recorder.node
            self._clock = (None if self._realtime else
                           node.create_publisher(Clock, CLOCK_TOPIC, PROFILES[QosKind.CLOCK]))
            self._start = node.create_publisher(Header, START_TOPIC, PROFILES[QosKind.GATE])
        except BaseException:
            self._recorder.close()
            raise

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Leave DDS and close the bag (idempotent), with every copy still held."""
        for topic, (_, copies) in self._copies_of.items():
            self._write_copies(topic, [(self._sim_ns, copies.rest())])
        self._recorder.close()

    def spin(self, seconds: float) -> None:
        """Handle what arrives for up to ``seconds`` (s)."""
        self._recorder.spin(seconds)

    def drain(self) -> None:
        """Record what is still in flight (:meth:`BagRecorder.drain`)."""
        self._recorder.drain()

    @property
    def messages(self) -> int:
        """Messages recorded so far."""
        return self._recorder.messages

    @property
    def created_at(self) -> float:
        """Monotonic time (s) the recorder was made."""
        return self._recorder.created_at

    @property
    def last_arrival(self) -> float:
        """Monotonic time (s) of the last message (or of the creation)."""
        return self._recorder.last_arrival

    @property
    def missing_nodes(self) -> list[str]:
        """Nodes not yet ready."""
        return sorted(set(self.plan.nodes) - self._ready)

    @property
    def unmatched(self) -> list[str]:
        """Topics whose subscription has not yet matched all its publishers, and ``/clock``
        if its publisher has not yet matched all its subscriptions."""
        subscriptions = self._recorder.subscriptions
        missing = [f"{topic} ({subscriptions[topic].get_publisher_count()} of {count} "
                   "publishers)" for topic, count in self.plan.publishers.items()
                   if subscriptions[topic].get_publisher_count() < count]
        if self._clock is not None and (
                self._clock.get_subscription_count() < self.plan.clock_subscribers):
            missing.append(f"{CLOCK_TOPIC} ({self._clock.get_subscription_count()} of "
                           f"{self.plan.clock_subscribers} subscriptions)")
        return missing

    def try_start(self) -> bool:
        """Open the gate once every node is ready and every publisher matched; whether open."""
        if self.started_at is None and not self.missing_nodes and not self.unmatched:
            self._open_gate()
        return self.started_at is not None

    @property
    def sim_time(self) -> float:
        """How far the run has got (s)."""
        if self._realtime:
            return 0.0 if self.started_at is None else time.monotonic() - self.started_at
        return max(self.lockstep.clock_step, 0) * self.plan.dt

    def _sim_log_time(self, topic: Topic, raw: bytes, received: int) -> int | None:
        if topic.name in self._copies_of:
            return None  # at the step its link's status places it in (_on_link)
        return self._stamp_log_time(topic, raw, received)

    def _stamp_log_time(self, topic: Topic, raw: bytes, _received: int) -> int:
        stamp = first_stamp_ns(raw, topic.msgtype)
        return self._sim_ns if stamp is None else stamp

    def _on_message(self, topic: Topic, raw: bytes, _received: int) -> None:
        if topic.name == READY_TOPIC:
            self._on_ready(raw)
            return
        if self._realtime:
            return  # the clock and the end are lockstep's; realtime ends by wall time
        if topic.name in self._copies_of or topic.name in self._link_of_status:
            self._on_link(topic, raw)
            return
        stamp = first_stamp_ns(raw, topic.msgtype)
        if stamp is None:
            return
        if topic.name in self._robot_of_odom:
            for k in self.lockstep.odometry(self._robot_of_odom[topic.name], stamp):
                self._tick(k)
        elif topic.name in self._robot_of_cmd:
            self.lockstep.command(self._robot_of_cmd[topic.name], stamp)

    def _on_link(self, topic: Topic, raw: bytes) -> None:
        if topic.name in self._copies_of:
            _, copies = self._copies_of[topic.name]
            self._write_copies(topic.name, copies.copy(raw))
            return
        delivered = self._link_of_status[topic.name]
        name, copies = self._copies_of[delivered]
        try:
            stamp_ns, count = link_step(raw, name)
        except BadMessageError:
            return  # recorded as it came; the link node itself is the one that counts
        self._write_copies(delivered, copies.status(stamp_ns, count))

    def _write_copies(self, topic: str, steps: list[tuple[int, list[bytes]]]) -> None:
        for log_ns, raws in steps:
            for raw in raws:
                self._recorder.write(self._topic_of[topic], log_ns, raw)

    def _on_ready(self, raw: bytes) -> None:
        self._ready.add(deserialize_message(raw, String).data)
        self.try_start()

    def _open_gate(self) -> None:
        header = Header()
        if self._realtime:
            header.stamp = _time(time.time_ns())
        self.started_at = time.monotonic()
        self._start.publish(header)

    def _tick(self, k: int) -> None:
        self._sim_ns = step_stamp(k, self.plan.dt)
        assert self._clock is not None  # lockstep
        if not self._halted:
            self._clock.publish(Clock(clock=_time(self._sim_ns)))
            if self._live is not None:
                self._live.time(self._sim_ns)

    def halt(self) -> None:
        """Lockstep: publish no more ``/clock``, so the run stops within a step and what it
        has sent can be drained."""
        self._halted = True

    @property
    def finished(self) -> bool:
        """Whether the run has reached its end."""
        if self.started_at is None:
            return False
        if self._realtime:
            return time.monotonic() - self.started_at >= self.plan.duration
        return self.lockstep.finished


def _time(nanoseconds: int) -> Time:
    sec, nanosec = divmod(nanoseconds, NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


class _Progress:
    """``t = 12.3 / 40.0 s`` on stderr, redrawn in place, only when stderr is a terminal."""

    def __init__(self, total: float, mode: RunMode) -> None:
        self._total, self._mode = total, mode
        self._shown = sys.stderr.isatty()
        self._redraw = Every(0.2, now=True)

    def show(self, t: float, force: bool = False) -> None:
        if self._shown and (self._redraw.due() or force):
            sys.stderr.write(f"\r{self._mode.value}: t = {t:7.2f} / {self._total:.2f} s")
            sys.stderr.flush()

    def done(self) -> None:
        if self._shown:
            sys.stderr.write("\n")


def record(plan: RecordPlan, bag: Path, domain_id: int, check: Callable[[], None],
           stop: StopRequest, on_start: Callable[[], None] | None = None,
           launch: Callable[[], None] | None = None, live: LiveServer | None = None
           ) -> Recording:
    """Record a run from the gate to its end: ``launch`` (if given) starts the run's
    processes once the recorder's endpoints exist; ``check`` (raises if a child died) is called
    between executor slices and ``on_start`` once the gate has opened; each message recorded
    also goes to ``live`` (if given); return early, with what was recorded, on ``stop``."""
    progress = _Progress(plan.duration, plan.mode)
    with Recorder(plan, bag, domain_id, live) as recorder:
        # Its endpoints are made before any peer exists: made after, each one waited on the
        # discovery of every participant (8 minutes for 200 of them with 101 nodes running).
        if launch is not None:
            launch()
        try:
            _until(recorder, recorder.try_start, check, stop,
                   lambda: _gate_timeout(recorder), None)
            started = recorder.started_at if recorder.started_at is not None else time.monotonic()
            gate = started - recorder.created_at
            if stop.signal is None:
                print(f"fwds run: all {len(plan.nodes)} nodes ready after {gate:.1f} s; "
                      "running", flush=True)
                if on_start is not None:
                    on_start()
            _until(recorder, lambda: recorder.finished, check, stop,
                   lambda: _stalled(recorder), progress)
            ran = time.monotonic() - started
            if plan.mode is RunMode.LOCKSTEP:
                # What is still in flight after the last step, or after a stop (nothing new is
                # published once the clock halts): a state's command is in the bag with it.
                recorder.halt()
                recorder.drain()
        finally:
            progress.show(recorder.sim_time, force=True)
            progress.done()
        if stop.signal is None and plan.mode is RunMode.LOCKSTEP:
            missing = recorder.lockstep.shortfall()
            if missing:
                raise RunFailedError(f"the recording lost messages ({'; '.join(missing)}); "
                                     f"the bag {bag} is incomplete")
        return Recording(bag, recorder.messages, recorder.sim_time,
                         stop.signal, gate, ran)


def _until(recorder: Recorder, done: Callable[[], bool], check: Callable[[], None],
           stop: StopRequest, failure: Callable[[], str | None],
           progress: _Progress | None) -> None:
    looks = Every(CHECK_PERIOD, now=True)
    while not done() and stop.signal is None:
        recorder.spin(SLICE)
        if not looks.due():
            continue
        check()
        problem = failure()
        if problem is not None:
            raise RunFailedError(problem)
        if progress is not None:
            progress.show(recorder.sim_time)


def _gate_timeout(recorder: Recorder) -> str | None:
    if time.monotonic() - recorder.last_arrival < GATE_TIMEOUT:
        return None
    return (f"start gate: nothing happened for {GATE_TIMEOUT:g} s; nodes not ready: "
            f"{', '.join(recorder.missing_nodes) or 'none'}; topics not matched: "
            f"{', '.join(recorder.unmatched) or 'none'} (see the nodes' logs)")


def _stalled(recorder: Recorder) -> str | None:
    if time.monotonic() - recorder.last_arrival < STALL_TIMEOUT:
        return None
    waiting = (recorder.lockstep.waiting_for() if recorder.plan.mode is RunMode.LOCKSTEP
               else "any message")
    return f"the run stalled: nothing arrived for {STALL_TIMEOUT:g} s, waiting for {waiting}"
