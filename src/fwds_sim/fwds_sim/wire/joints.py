"""What the contract's ``sensor_msgs/JointState`` topics share: the drive joints, and the
checks a reader makes of what it takes (the numbers finite, the steering angle physical, the
joints it needs named with their values).

A check that fails raises :class:`~fwds_sim.wire.errors.BadMessageError` with its
:class:`~fwds_sim.wire.errors.RejectReason`. Messages of either library are read by field name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from fwds_kinematics.state import ModelKind
from fwds_sim.wire.contract import DRIVE_JOINTS, STEER_JOINT
from fwds_sim.wire.errors import BadMessageError, RejectReason

MAX_STEER_MAGNITUDE = 0.5 * math.pi
"""No steering angle past 90 deg is physical (|phi| = pi/2 is the FWDS car's limit)."""
DRIVE_JOINT_NAMES = frozenset(DRIVE_JOINTS.values())
"""The drive joints of every model."""
MODEL_OF_DRIVE_JOINT = {joint: model for model, joint in DRIVE_JOINTS.items()}
"""The model whose drive joint each is."""

JointState = Any
"""A ``sensor_msgs/JointState`` of either message library, read by field name."""


def require_finite(what: str, values: Sequence[float]) -> None:
    """Refuse ``values`` (of ``what``) unless every one is finite."""
    if not all(math.isfinite(v) for v in values):
        raise BadMessageError(RejectReason.NOT_FINITE, f"{what}: {list(values)}")


def require_steer(phi: float) -> None:
    """Refuse a steering angle (rad) past 90 deg."""
    if abs(phi) > MAX_STEER_MAGNITUDE:
        raise BadMessageError(RejectReason.STEER_RANGE, f"|{STEER_JOINT}| = {abs(phi)!r} > pi/2")


def joint_values(msg: JointState, wanted: Sequence[str], positions: bool
                 ) -> tuple[list[float], list[float]]:
    """The (positions, velocities) of the ``wanted`` joints, checked for presence and length
    (the readings check the numbers)."""
    names = list(msg.name)
    missing = [n for n in wanted if n not in names]
    if missing:
        raise BadMessageError(RejectReason.MISSING_JOINT, f"no {missing} among {names}")
    if len(msg.velocity) != len(names) or (positions and len(msg.position) != len(names)):
        raise BadMessageError(RejectReason.MALFORMED,
                              f"{len(names)} names, {len(msg.position)} positions, "
                              f"{len(msg.velocity)} velocities")
    index = [names.index(n) for n in wanted]
    position = [float(msg.position[i]) for i in index] if positions else []
    velocity = [float(msg.velocity[i]) for i in index]
    return position, velocity


def drive_joint(msg: JointState, model: ModelKind | None) -> str:
    """The drive joint of ``model``, or (``None``) whichever drive joint ``msg`` names."""
    if model is not None:
        return DRIVE_JOINTS[model]
    found = next((str(n) for n in msg.name if n in DRIVE_JOINT_NAMES), None)
    if found is None:
        raise BadMessageError(RejectReason.MISSING_JOINT,
                              f"no drive joint {sorted(DRIVE_JOINT_NAMES)} among {list(msg.name)}")
    return found
