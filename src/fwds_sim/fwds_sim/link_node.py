"""One follower's imperfect link (docs/dds_stack.md, "Links"), like a domain bridge that
delays, drops, duplicates, reorders and damages what it passes on: its posture link
(``carries: posture``) or its command link (``carries: command``).

Subscribes the sent side (raw CDR): the posture broadcast of the robot the follower follows
(``source``: ``/formation/leader_posture`` or ``/formation/<robot>/posture``), or
``/<robot>/cmd_drive``;
republishes each copy that the link model (:mod:`fwds_kinematics.link`, the batch
simulator's) lets through, its bytes as sent or damaged (:mod:`fwds_sim.wire.damage`), on
``/<robot>/leader_posture`` or ``/<robot>/cmd_drive_delivered``, and after each message its
status on ``/<robot>/link_status`` or ``/<robot>/command_link_status``.

- lockstep: the message of step ``k`` (stamped ``t_k``: a leader posture, or the command
  answering state ``k``) is message ``k`` of the link's stream, sent at ``t_k``; on it the node
  republishes every copy due by step ``k`` (in the order they arrive), then its status stamped
  ``t_k`` with how many that was, so that the receiver (the follower's controller, or its car)
  knows when step ``k``'s copies are all in. A message with another stamp is rejected.
- realtime: a message stamped ``t`` is sent at ``t`` (s since the run's start, for the outage
  windows) and each copy republished its own extra delay after it arrived here, on the wall
  clock (a timer every :data:`REALTIME_TICK`).

Run by hand: ``python -m fwds_sim.link_node --ros-args --params-file FILE``.
"""

from __future__ import annotations

import contextlib
import heapq
import struct
from collections import Counter
from dataclasses import dataclass
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from fwds_kinematics.errors import ConfigError
from fwds_kinematics.link import (
    Bursts,
    CorruptionKind,
    Delivery,
    Fate,
    InFlight,
    Jitter,
    JitterKind,
    Link,
    LinkSpec,
    Outcome,
)
from fwds_sim.ros.clock import clock_ns
from fwds_sim.ros.gate import StartGate
from fwds_sim.ros.inputs import RejectionCounter
from fwds_sim.ros.origin import GuardedNode
from fwds_sim.ros.params import NON_NEGATIVE, POSITIVE, Common, Parameters, Range, read_common
from fwds_sim.ros.qos import deadline_qos
from fwds_sim.ros.spin import run
from fwds_sim.wire.contract import (
    LEADER_POSTURE_TOPIC,
    Carried,
    LinkTopics,
    RunMode,
    is_posture_broadcast,
    link_topics,
)
from fwds_sim.wire.damage import damage
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.status import LinkStatus, diagnostic_array_cdr, link_fields
from fwds_sim.wire.time import NS_PER_S, header_stamp_ns, nanoseconds

REALTIME_TICK = 0.002
"""Realtime: how often (s) the node looks for copies due (their delay's resolution)."""

PROBABILITY = Range(0.0, 1.0)
NO_JITTER = "none"


def read_link(p: Parameters) -> LinkSpec:
    """The ``link.*`` parameters (:func:`fwds_bringup.launch.params` writes them) as a spec."""
    jitter_kind = p.string("link.jitter.kind", "jitter distribution, or none", NO_JITTER,
                           choices=[NO_JITTER, *(k.value for k in JitterKind)])
    jitter = None if jitter_kind == NO_JITTER else Jitter(
        JitterKind(jitter_kind),
        p.number("link.jitter.scale", "jitter scale (s)", 0.0, NON_NEGATIVE),
        p.number("link.jitter.bound", "jitter bound (s)", 0.0, NON_NEGATIVE))
    bursts = p.numbers("link.bursts", "Gilbert-Elliott [p, r, loss_good, loss_bad], or [] for "
                       "none", PROBABILITY, default=())
    if len(bursts) not in (0, 4):
        raise p.error("link.bursts", "[] or four probabilities [p, r, loss_good, loss_bad]",
                      bursts)
    windows = p.numbers("link.outages", "outage windows flattened: t_start, t_end, ...",
                        NON_NEGATIVE, default=())
    if len(windows) % 2:
        raise p.error("link.outages", "an even count of times (t_start, t_end pairs)", windows)
    delay = p.number("link.delay", "fixed delay (s)", 0.0, NON_NEGATIVE)
    loss = p.number("link.loss", "independent loss probability", 0.0, PROBABILITY)
    duplicate = p.number("link.duplicate", "duplication probability", 0.0, PROBABILITY)
    reorder = p.number("link.reorder", "probability of holding a copy back", 0.0, PROBABILITY)
    reorder_delay = p.number("link.reorder_delay", "extra delay of a copy held back (s)", 0.0,
                             NON_NEGATIVE)
    corrupt = p.number("link.corrupt", "corruption probability", 0.0, PROBABILITY)
    corruption = CorruptionKind(p.string(
        "link.corruption", "how a corrupted message is damaged", CorruptionKind.NAN.value,
        choices=[k.value for k in CorruptionKind]))
    seed = p.integer("link.seed", "the link's seed", 0, minimum=0)
    try:  # what the link model itself refuses (a seed out of range, a window backwards)
        return LinkSpec(delay, jitter, loss, Bursts(*bursts) if bursts else None, duplicate,
                        reorder, reorder_delay, corrupt, corruption,
                        tuple(zip(windows[::2], windows[1::2], strict=True)), seed)
    except ConfigError as error:
        raise p.error(f"link.{error.field}", error.allowed, error.found) from None


@dataclass(frozen=True)
class LinkConfig:
    """The link node's parameters: the common ones (``robot`` is the follower), what the link
    carries, the link, its stream number, and the posture deadline offered downstream in
    realtime."""

    common: Common
    carries: Carried
    spec: LinkSpec
    stream: int
    stale_timeout: float
    source: str = LEADER_POSTURE_TOPIC
    """A posture link's sent side: the broadcast of the robot the follower follows."""

    @property
    def topics(self) -> LinkTopics:
        """The link's topics and status name."""
        return link_topics(self.common.robot, self.carries, self.source)

    @staticmethod
    def read(p: Parameters) -> LinkConfig:
        """Declare, read and check the parameters (raises ConfigError)."""
        common = read_common(p)
        carries = Carried(p.string(
            "carries", "what the link carries: the leader's posture to the follower, or its "
            "controller's commands to its car", Carried.POSTURE.value,
            choices=[c.value for c in Carried]))
        source = p.string("source", "a posture link's sent side: the posture broadcast of the "
                          "robot the follower follows", LEADER_POSTURE_TOPIC,
                          allowed="the leader's or a followed follower's posture topic")
        if not is_posture_broadcast(source):
            raise p.error("source", "the leader's or a followed follower's posture topic",
                          source)
        topics = link_topics(common.robot, carries, source)
        common.check_topics(p, [topics.delivered, topics.status], [topics.sent])
        spec = read_link(p)
        stream = p.integer("stream", "the link's stream among links sharing a spec (the "
                           "follower's place in the formation)", 0, minimum=0)
        stale_timeout = p.number("stale_timeout", "realtime: the posture deadline offered to "
                                 "the follower (s)", 0.5, POSITIVE)
        p.reject_unknown()
        return LinkConfig(common, carries, spec, stream, stale_timeout, source)


class LinkNode(GuardedNode):
    """A follower's posture or command link: one per impaired link. ``node_name`` and
    ``kwargs`` go to ``rclpy.Node``."""

    def __init__(self, node_name: str = "link", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        # A refusal leaves the node to the process's exit (spin.run_nodes says why).
        self.config = LinkConfig.read(Parameters(self))
        c = self.config
        self._lockstep = c.common.mode is RunMode.LOCKSTEP
        self._link = Link(c.spec, c.stream)
        self._in_flight = InFlight(c.common.dt)
        """Lockstep: the copies on their way, by step."""
        self._wall: list[tuple[int, int, int, Delivery]] = []
        """Realtime: the copies on their way, by the wall time (ns) they are due."""
        self._sent: dict[int, bytes] = {}
        """The bytes of each message with copies still on their way, by index."""
        self._pending: Counter[int] = Counter()
        self._counts: Counter[str] = Counter()
        self._start_ns = 0
        self._early: list[bytes] = []
        """Messages that came before this node saw the start (their sender may see it
        first)."""
        self._rejections = RejectionCounter(self)
        topics = c.topics
        # Realtime: the controller requests the posture deadline, so it must be offered.
        deadline = not self._lockstep and c.carries is Carried.POSTURE
        self._pub = self.create_publisher(
            JointState, topics.delivered,
            deadline_qos(c.stale_timeout, c.common.output_spec) if deadline
            else c.common.output_qos)
        self._status_pub = self.create_publisher(DiagnosticArray, topics.status,
                                                 c.common.output_qos)
        self._origins = self.guard_inputs(c.common.sources, self._rejections)
        self._sub = self._origins.subscribe(JointState, topics.sent, self._on_message,
                                            c.common.input_qos, raw=True)
        self._gate = StartGate(self, [self._pub, self._status_pub], [self._sub], c.common,
                               self._on_start)

    def _on_start(self, start: Header) -> None:
        self._start_ns = start.stamp.sec * NS_PER_S + start.stamp.nanosec
        if not self._lockstep:
            self.create_timer(REALTIME_TICK, self._on_tick)
        for raw in self._early:
            self._on_message(raw)
        self._early.clear()

    def _on_message(self, raw: bytes) -> None:
        if not self._gate.started:
            self._early.append(raw)
            return
        try:
            stamp_ns = self._stamp(raw)
        except BadMessageError as error:
            self._rejections.reject(self.config.topics.sent, error)
            self._publish_status(clock_ns(self.get_clock()), 0)
            return
        index = self._link.next_index
        if self._lockstep:
            outcome = self._link.send(index * self.config.common.dt)
            self._keep(raw, outcome)
            self._in_flight.put(outcome)
            delivered = self._deliver(self._in_flight.due(index))
        else:
            received_ns = clock_ns(self.get_clock())
            sent_at = (stamp_ns - self._start_ns) / NS_PER_S
            outcome = self._link.send(sent_at)
            self._keep(raw, outcome)
            for copy in outcome.deliveries:
                due = received_ns + nanoseconds(copy.arrival - sent_at)
                heapq.heappush(self._wall, (due, copy.index, copy.copy, copy))
            delivered = self._deliver(self._due_now())
        self._publish_status(stamp_ns, delivered)

    def _stamp(self, raw: bytes) -> int:
        """The message's stamp; lockstep: it must be the next step's."""
        try:
            stamp_ns = header_stamp_ns(raw)
        except (struct.error, IndexError):
            raise BadMessageError(RejectReason.MALFORMED, "too short for a stamped "
                                  "JointState") from None
        if self._lockstep:
            k = self._link.next_index
            expected = nanoseconds(k * self.config.common.dt)
            if stamp_ns != expected:
                raise BadMessageError(RejectReason.WRONG_STAMP, f"stamp {stamp_ns} ns, waiting "
                                      f"for step {k} ({expected} ns)")
        return stamp_ns

    def _keep(self, raw: bytes, outcome: Outcome) -> None:
        for copy in outcome.deliveries:
            self._sent[copy.index] = raw
            self._pending[copy.index] += 1
        self._counts["duplicated"] += outcome.duplicated
        self._counts["held_back"] += outcome.held_back
        self._counts["corrupted"] += bool(outcome.deliveries and outcome.deliveries[0].corrupted)

    def _on_tick(self) -> None:
        self._deliver(self._due_now())

    def _due_now(self) -> list[Delivery]:
        now_ns = clock_ns(self.get_clock())
        due = []
        while self._wall and self._wall[0][0] <= now_ns:
            due.append(heapq.heappop(self._wall)[-1])
        return due

    def _deliver(self, copies: list[Delivery]) -> int:
        """Republish ``copies`` in order; how many."""
        for copy in copies:
            raw = self._sent[copy.index]
            self._pending[copy.index] -= 1
            if not self._pending[copy.index]:
                del self._pending[copy.index], self._sent[copy.index]
            if copy.corrupted:
                # Nothing there to damage: it could not have been a valid message anyway.
                with contextlib.suppress(ValueError):
                    raw = damage(raw, self.config.spec.corruption, copy.damage)
            self._pub.publish(raw)
        return len(copies)

    def _publish_status(self, stamp_ns: int, delivered_now: int) -> None:
        fates, counts = self._link.fates, self._counts
        status = LinkStatus(
            self.config.common.robot, delivered_now, self._link.next_index,
            fates[Fate.DELIVERED], fates[Fate.LOST], fates[Fate.OUTAGE], counts["duplicated"],
            counts["held_back"], counts["corrupted"], len(self._in_flight) + len(self._wall),
            self._rejections.counts(), self._origins.conflicts())
        self._status_pub.publish(diagnostic_array_cdr(
            stamp_ns, [link_fields(status, self.config.topics.status_name)]))


NODE_CLASS = LinkNode
"""The node this module runs (a process hosting several nodes makes them by it)."""


def main(args: list[str] | None = None) -> None:
    """Console script ``link``."""
    raise SystemExit(run(LinkNode, args))


if __name__ == "__main__":
    main()
