"""``fwds replay``'s shell: publish a :class:`~fwds_bringup.bag.schedule.ReplayPlan` over
loopback DDS, one publisher per topic of the message type the bag names, raw CDR bytes
published as recorded, a short bounded wait for subscribers already present, pause on a
terminal, and a clean stop on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import os
import select
import sys
import termios
import time
import tty
from dataclasses import dataclass
from types import TracebackType
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.signals import SignalHandlerOptions

from fwds_bringup.bag.schedule import ReplayPlan, timeline
from fwds_bringup.dds.env import check_confined
from fwds_bringup.dds.session import StopRequest, message_class, stop_on_signals
from fwds_sim.ros.qos import profile
from fwds_sim.wire.time import NS_PER_S

MATCH_TIMEOUT = 5.0
"""Longest wait (s) for a subscriber to show in the graph before the first message:
discovery takes 0.1 s or about 2 s here (docs/dds_stack.md, "This ROS 2"), longer on a loaded
machine."""

MATCH_PATIENCE = 10.0
"""Longest wait (s) for the publishers to match subscribers the graph already shows: under
load the match can trail the graph past :data:`MATCH_TIMEOUT`, and a reader drops what a
writer it has not matched sends (a CI run lost a replay's first 50 ms so)."""


MATCH_SETTLE = 0.5
"""Wait (s) after the publishers have matched, before the first message. A reader drops what
a writer sends before the reader's own side of the match is done, and that side cannot be
seen from here; the start gate measured it trailing by up to 0.3 s (docs/dds_stack.md)."""


ACK_TIMEOUT = 1.0
"""Longest wait (s), after the last message, for the subscribers to acknowledge what was
published (all publishers together)."""


SLICE = 0.05
"""Longest sleep (s) between two checks for a stop or a key press."""


class _Keys:
    """Key presses on a terminal, read without blocking (cbreak mode while in use)."""

    def __init__(self) -> None:
        self._fd = sys.stdin.fileno() if sys.stdin.isatty() else None
        self._saved: list[Any] | None = None

    def __enter__(self) -> _Keys:
        if self._fd is not None:
            self._saved = termios.tcgetattr(self._fd)
            tty.setcbreak(self._fd)
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if self._fd is not None and self._saved is not None:
            termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)

    def pressed(self) -> str:
        """The keys pressed since the last call ('' off a terminal)."""
        if self._fd is None or not select.select([self._fd], [], [], 0)[0]:
            return ""
        return os.read(self._fd, 64).decode(errors="replace")


@dataclass(frozen=True)
class ReplayResult:
    """How a replay ended: messages published, and the signal that stopped it if one did."""

    published: int
    interrupted_by: int | None


def play(plan: ReplayPlan, loop: bool, domain_id: int) -> ReplayResult:
    """Publish ``plan`` (for ever if ``loop``) in ``domain_id``, confined to loopback; space
    pauses and resumes on a terminal; SIGINT or SIGTERM stops between two messages."""
    check_confined({**os.environ, "ROS_DOMAIN_ID": str(domain_id)})
    classes = {t.name: message_class(t.msgtype) for t in plan.topics}
    stop = StopRequest()
    context = Context()
    published = 0
    with stop_on_signals(stop):
        rclpy.init(context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = rclpy.create_node("fwds_replay", context=context)
            publishers = {
                topic.name: node.create_publisher(classes[topic.name], topic.name,
                                                  profile(topic.qos))
                for topic in plan.topics}
            _await_subscribers(node, publishers, stop)
            with _Keys() as keys:
                origin = time.monotonic()
                paused_at: float | None = None
                for message in timeline(plan, None if loop else 1):
                    while stop.signal is None:
                        if " " in keys.pressed():
                            if paused_at is None:
                                paused_at = time.monotonic()
                                print("fwds replay: paused (space resumes)", file=sys.stderr)
                            else:
                                origin += time.monotonic() - paused_at
                                paused_at = None
                                print("fwds replay: resumed", file=sys.stderr)
                        wait = origin + message.at - time.monotonic()
                        if paused_at is None and wait <= 0:
                            break
                        time.sleep(SLICE if paused_at is not None else min(wait, SLICE))
                    if stop.signal is not None:
                        break
                    publishers[message.topic].publish(message.raw)
                    published += 1
            # A writer destroyed with unacknowledged samples drops them: the last messages would
            # never arrive.
            acked_by = time.monotonic() + ACK_TIMEOUT
            for publisher in publishers.values():
                left = max(acked_by - time.monotonic(), 0.0)
                publisher.wait_for_all_acked(Duration(nanoseconds=round(left * NS_PER_S)))
            node.destroy_node()  # type: ignore[no-untyped-call]
        finally:
            context.try_shutdown()
    return ReplayResult(published, stop.signal)


def _await_subscribers(node: Any, publishers: dict[str, Any], stop: StopRequest) -> None:
    """Until every publisher has matched the subscribers the graph shows on its topic, and
    the graph shows one at least, then :data:`MATCH_SETTLE` more; or until
    :data:`MATCH_TIMEOUT` (s) with none in the graph, :data:`MATCH_PATIENCE` with one there
    not matched yet: a reader drops what a writer it has not matched yet sends, so a waiting
    recorder would miss the first messages."""
    start = time.monotonic()
    while stop.signal is None:
        present = {name: node.count_subscribers(name) for name in publishers}
        seen = any(present.values())
        if seen and all(publisher.get_subscription_count() >= present[name]
                        for name, publisher in publishers.items()):
            time.sleep(MATCH_SETTLE)
            return
        if time.monotonic() - start >= (MATCH_PATIENCE if seen else MATCH_TIMEOUT):
            return
        time.sleep(SLICE)
