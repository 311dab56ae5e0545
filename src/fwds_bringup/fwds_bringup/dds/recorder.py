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
  and the log times equal a batch bag's.

Start gate (docs/dds_stack.md): wait for every node's name on ``/fwds/ready``, then publish
``/fwds/start``. Lockstep: publish ``/clock`` = t_k once every car's odometry of step k is
in, and end when every robot's command answering step ``steps`` is. Realtime: end once
``duration`` of wall time has passed since the start.

Everything runs in the calling thread (:func:`record`): rclpy's EventsExecutor is spun in
short slices, between which children, signals, stalls and progress are checked. The bag is
closed on every way out, so a run cut short leaves a readable bag of all it received.

The recording itself, without the gate or the clock, is :class:`BagRecorder`: any list of
topics into a bag, at receive times by default (``fwds recontrol`` and the replay tests use
it directly).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Time
from rclpy.context import Context
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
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
from rosbags.rosbag2.storage_mcap import McapWriter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header, String

from fwds_bringup.bag.format import SCENARIO_KEY, SCENARIO_NAME_KEY, TYPESTORE
from fwds_bringup.dds.errors import RunFailedError
from fwds_bringup.dds.lockstep import Lockstep, step_stamp
from fwds_bringup.dds.session import StopRequest, message_class
from fwds_bringup.launch.graph import RECORDER, Topic
from fwds_sim.ros.qos import PROFILES
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    READY_TOPIC,
    START_TOPIC,
    RunMode,
    cmd_drive_topic,
    odom_topic,
)
from fwds_sim.wire.qos import QosKind
from fwds_sim.wire.time import NS_PER_S, first_stamp_ns

GATE_TIMEOUT = 60.0
"""Wall time (s) without progress at the start gate (no node newly ready, nothing received)
after which the run has failed; starting a dozen nodes takes about 5 s here."""


STALL_TIMEOUT = 20.0
"""Wall time (s) without any message, once started, after which the run has failed."""


QUIET_TIME = 0.3
"""Lockstep: after the last command, wait until nothing has arrived for this long (s) ..."""


DRAIN_LIMIT = 3.0
"""... but no longer than this (s), so in-flight messages of the last step are recorded."""


SLICE = 0.05
"""Longest time (s) spent inside the executor between two checks of the shell."""


FLUSH_PERIOD = 0.2
"""Longest wall time (s) a received message waits in memory before it is in the bag file: the
MCAP writer collects messages into chunks of 1 MiB (about 0.5 s of a lockstep run, 1.6 s of a
realtime one), and a recorder that dies (SIGKILL, a crash in rclpy) loses its open chunk."""


CHECK_PERIOD = 0.05
"""Shortest time (s) between two looks at the children, for a stall and at the progress line.
Each slice handles one arrival; a ``waitpid`` per child per arrival cost the recorder, the
run's busiest process, about a seventh of its time."""



class Every:
    """Due at most once every ``period`` (s) of monotonic time; first after ``period`` or, with
    ``now``, at once."""

    def __init__(self, period: float, *, now: bool = False) -> None:
        self._period = period
        self._next = time.monotonic() + (0.0 if now else period)

    def due(self) -> bool:
        """Whether the period is up; if so, the next one starts now."""
        now = time.monotonic()
        if now < self._next:
            return False
        self._next = now + self._period
        return True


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


def _qos_time(nanoseconds: int) -> QosTime:
    sec, nsec = divmod(nanoseconds, NS_PER_S)
    return QosTime(sec=sec, nsec=nsec)


def offered_qos(profile: QoSProfile) -> Qos:
    """A publisher's QoS as rosbag2 metadata records it."""
    return Qos(QosHistory[profile.history.name], profile.depth,
               QosReliability[profile.reliability.name], QosDurability[profile.durability.name],
               _qos_time(profile.deadline.nanoseconds), _qos_time(profile.lifespan.nanoseconds),
               QosLiveliness[profile.liveliness.name],
               _qos_time(profile.liveliness_lease_duration.nanoseconds),
               profile.avoid_ros_namespace_conventions)


LogTime = Callable[[Topic, bytes, int], int]
"""A message's log time (ns) from its topic, CDR bytes and receive time (ns since the epoch)."""


OnMessage = Callable[[Topic, bytes, int], None]
"""Called with each message (topic, CDR bytes, receive time in ns) once it is written."""


def receive_time(_topic: Topic, _raw: bytes, received_ns: int) -> int:
    """The default log time: when the message arrived (ns since the epoch)."""
    return received_ns


class BagRecorder:
    """A node of its own (own rclpy context in ``domain_id``) recording ``topics`` into a new
    bag (rosbag2 version 9, MCAP): one raw subscription per topic, the CDR bytes written as
    they arrive at ``log_time``, each topic with the QoS its publishers offer. Use as a context
    manager: leaving it leaves DDS and closes the bag.

    A topic's bag connection (with the offered QoS) is made between two spins once its
    subscription has matched ``publishers[topic]`` publishers (default 1), else at its first
    message: made at the first message it cost about 2 ms, during which the messages behind
    it waited, and at receive times that showed as 20-30 ms of lag over a replay's first
    messages. The message definitions are generated up front for the same reason."""

    def __init__(self, topics: Sequence[Topic], bag: Path, domain_id: int, *,
                 node_name: str = RECORDER, custom_data: Mapping[str, str] | None = None,
                 log_time: LogTime = receive_time, on_message: OnMessage | None = None,
                 publishers: Mapping[str, int] | None = None) -> None:
        self.bag = bag
        self._pending = {topic.name: (topic, max((publishers or {}).get(topic.name, 1), 1))
                         for topic in topics}
        """Topics without a connection yet, with the publishers to wait for."""
        self.messages = 0
        self.created_at = time.monotonic()
        self.last_arrival = self.created_at
        """Monotonic time (s) of the last message received (or of the creation)."""
        self._log_time = log_time
        self._on_message = on_message
        self._connections: dict[str, Connection] = {}
        self._definitions: dict[str, tuple[str, str]] = {}
        for topic in topics:
            self._definition(topic.msgtype)
        self._closed = False
        self._flush = Every(FLUSH_PERIOD)
        self._context = Context()
        rclpy.init(context=self._context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            self.node = Node(node_name, context=self._context)
            self._executor = EventsExecutor(context=self._context)
            self._executor.add_node(self.node)
            self.subscriptions = {topic.name: self.node.create_subscription(
                message_class(topic.msgtype), topic.name, self._handler(topic),
                PROFILES[topic.qos], raw=True) for topic in topics}
            self._writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
            for key, value in (custom_data or {}).items():
                self._writer.set_custom_data(key, value)
            self._writer.open()
        except BaseException:
            self._context.try_shutdown()
            raise

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def close(self) -> None:
        """Leave DDS and close the bag (idempotent)."""
        if self._closed:
            return
        self._closed = True
        # The bag first: tearing DDS down can crash the process (rclpy's EventsExecutor, seen
        # once in some twenty runs as a segfault in destroy_node), and must not cost the bag.
        try:
            self._writer.close()
        finally:
            self._executor.shutdown()
            self.node.destroy_node()  # type: ignore[no-untyped-call]
            self._context.try_shutdown()

    def spin(self, seconds: float) -> None:
        """Handle what arrives for up to ``seconds`` (s); at most every :data:`FLUSH_PERIOD`,
        put what has been written into the file."""
        if self._pending:
            self._connect_matched()
        self._executor.spin_once(timeout_sec=seconds)
        if self._flush.due():
            self.flush()

    def flush(self) -> None:
        """Close the MCAP chunk being collected and hand the file's buffer to the OS: what was
        written so far survives this process's death (a bag cut short is read up to its last
        whole chunk)."""
        storage = self._writer.storage
        assert isinstance(storage, McapWriter)  # the MCAP storage plugin, opened
        if storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()

    def _connect_matched(self) -> None:
        for name, (topic, count) in list(self._pending.items()):
            if self.subscriptions[name].get_publisher_count() >= count:
                self._connection(topic)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Spin in :data:`SLICE` slices until ``done()`` or ``timeout`` (s); whether done."""
        end = time.monotonic() + timeout
        while not done():
            if time.monotonic() >= end:
                return False
            self.spin(SLICE)
        return True

    def drain(self, quiet: float = QUIET_TIME, limit: float = DRAIN_LIMIT) -> None:
        """Record what is still in flight: until nothing has arrived for ``quiet`` (s), but
        no longer than ``limit`` (s)."""
        end = time.monotonic() + limit
        while time.monotonic() < end and time.monotonic() - self.last_arrival < quiet:
            self.spin(SLICE)

    def write(self, topic: Topic, log_ns: int, raw: bytes) -> None:
        """Write ``raw`` on ``topic`` at ``log_ns`` (also for what this process publishes)."""
        self._writer.write(self._connection(topic), log_ns, raw)
        self.messages += 1

    def _connection(self, topic: Topic) -> Connection:
        connection = self._connections.get(topic.name)
        if connection is None:
            # Asked once per topic, once its publishers are matched (or at its first message).
            offered = [offered_qos(info.qos_profile)
                       for info in self.node.get_publishers_info_by_topic(topic.name)]
            msgdef, digest = self._definition(topic.msgtype)
            connection = self._writer.add_connection(topic.name, topic.msgtype, msgdef=msgdef,
                                                     rihs01=digest,
                                                     offered_qos_profiles=offered)
            self._connections[topic.name] = connection
            self._pending.pop(topic.name, None)
        return connection

    def _definition(self, msgtype: str) -> tuple[str, str]:
        """``msgtype``'s message definition and type hash (RIHS01), as the bag records them."""
        definition = self._definitions.get(msgtype)
        if definition is None:
            msgdef, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
            definition = (msgdef, TYPESTORE.hash_rihs01(msgtype))
            self._definitions[msgtype] = definition
        return definition

    def _handler(self, topic: Topic) -> Callable[[bytes], None]:
        def on_message(raw: bytes) -> None:
            received = time.time_ns()
            self.last_arrival = time.monotonic()
            self.write(topic, self._log_time(topic, raw, received), raw)
            if self._on_message is not None:
                self._on_message(topic, raw, received)

        return on_message


class Recorder:
    """The run's recorder node and its bag: a :class:`BagRecorder` of every topic of the run
    that also runs the start gate and (lockstep) the clock. Use as a context manager: leaving
    it closes the bag."""

    def __init__(self, plan: RecordPlan, bag: Path, domain_id: int) -> None:
        self.plan = plan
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
        self._recorder = BagRecorder(
            plan.topics, bag, domain_id,
            custom_data={SCENARIO_KEY: plan.scenario_text, SCENARIO_NAME_KEY: plan.scenario_name},
            log_time=receive_time if self._realtime else self._sim_log_time,
            on_message=self._on_message, publishers=plan.publishers)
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
        """Leave DDS and close the bag (idempotent)."""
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

    def _sim_log_time(self, topic: Topic, raw: bytes, _received: int) -> int:
        stamp = first_stamp_ns(raw, topic.msgtype)
        return self._sim_ns if stamp is None else stamp

    def _on_message(self, topic: Topic, raw: bytes, _received: int) -> None:
        if topic.name == READY_TOPIC:
            self._on_ready(raw)
            return
        if self._realtime:
            return  # the clock and the end are lockstep's; realtime ends by wall time
        stamp = first_stamp_ns(raw, topic.msgtype)
        if stamp is None:
            return
        if topic.name in self._robot_of_odom:
            for k in self.lockstep.odometry(self._robot_of_odom[topic.name], stamp):
                self._tick(k)
        elif topic.name in self._robot_of_cmd:
            self.lockstep.command(self._robot_of_cmd[topic.name], stamp)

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
           stop: StopRequest) -> Recording:
    """Record a run from the gate to its end, calling ``check`` (raises if a child died)
    between executor slices; return early, with what was recorded, on ``stop``."""
    progress = _Progress(plan.duration, plan.mode)
    with Recorder(plan, bag, domain_id) as recorder:
        try:
            _until(recorder, recorder.try_start, check, stop,
                   lambda: _gate_timeout(recorder), None)
            started = recorder.started_at if recorder.started_at is not None else time.monotonic()
            gate = started - recorder.created_at
            if stop.signal is None:
                print(f"fwds run: all {len(plan.nodes)} nodes ready after {gate:.1f} s; "
                      "running", flush=True)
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
