"""The wire layer's errors: a message a node must reject, and why (counted per reason)."""

from __future__ import annotations

import enum
from collections.abc import Mapping

from fwds_kinematics.errors import FwdsError


class RejectReason(enum.Enum):
    """Why a node refused a message; the value names its diagnostics key (:func:`reason_key`)."""

    NOT_FINITE = "not_finite"
    WRONG_FRAME = "wrong_frame"
    MISSING_JOINT = "missing_joint"
    MALFORMED = "malformed"
    """Array lengths that do not match the joint names, or not a planar unit quaternion."""
    STEER_RANGE = "steer_out_of_range"
    """|phi| > pi/2."""
    WRONG_STAMP = "wrong_stamp"
    """Lockstep: not the stamp of the step the node is waiting for."""
    FUTURE_STAMP = "future_stamp"
    """Realtime: more than the allowed lead ahead of the node's clock."""
    STALE_STAMP = "stale_stamp"
    """Realtime: older than the node's stale (or command) timeout."""
    DUPLICATE = "duplicate"
    """Realtime: a leader posture stamped as the newest one taken (a link's duplicate)."""
    OUT_OF_ORDER = "out_of_order"
    """Realtime: a leader posture stamped before the newest one taken (overtaken on a link)."""
    FOREIGN_PUBLISHER = "foreign_publisher"
    """Sent by a publisher the node does not trust on that topic (:mod:`fwds_sim.wire.origin`)."""


def reason_key(reason: RejectReason) -> str:
    """The diagnostics key counting rejections for ``reason``, e.g. ``rejected.not_finite``."""
    return f"rejected.{reason.value}"


class BadMessageError(FwdsError):
    """A message a node must reject: ``reason`` is counted, ``detail`` says what was wrong."""

    def __init__(self, reason: RejectReason, detail: str) -> None:
        self.reason = reason
        self.detail = detail
        super().__init__(f"{reason.value}: {detail}")


Rejections = Mapping[RejectReason, int]
"""Rejected messages per reason (reasons never seen may be absent)."""
