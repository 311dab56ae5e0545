"""``/clock``: sim time as ``rosgraph_msgs/Clock``, published by the recorder in lockstep.

The message's one home: built over a kit, its layout, a whole topic packed at once (for the
batch bag writer), and its reading.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from fwds_kinematics.arrays import IntArray
from fwds_sim.wire import cdr
from fwds_sim.wire.contract import CLOCK_TYPE
from fwds_sim.wire.kit import MessageKit, stamp_message
from fwds_sim.wire.time import from_time


def clock_message(kit: MessageKit, stamp_ns: int) -> Any:
    """Sim time ``stamp_ns``, built with ``kit``."""
    return kit.make(CLOCK_TYPE, clock=stamp_message(kit, stamp_ns))


@cache
def clock_layout() -> cdr.Layout:
    """The topic's layout: fields ``sec``, ``nanosec``."""
    return cdr.clock_layout()


def clock_payloads(stamps: IntArray) -> list[bytes]:
    """A whole topic: one message per stamp (ns)."""
    recs = cdr.records(clock_layout(), len(stamps))
    cdr.stamp_fields(recs, stamps)
    return cdr.pack(recs)


def parse_clock(msg: Any) -> int:
    """The sim time of a ``/clock`` message (ns)."""
    return from_time(msg.clock)
