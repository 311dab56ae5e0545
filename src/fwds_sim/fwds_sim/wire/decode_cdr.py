"""Readers of the topic contract's messages straight from their CDR, one message at a time.

A node's input is one of the project's fixed layouts (:mod:`fwds_sim.wire.encode_cdr`, which
the nodes publish), so its numbers sit at fixed byte offsets: these read them with one
``struct`` call and apply :mod:`fwds_sim.wire.decode`'s checks to them, the readings equal to
those of the message's deserialized form (tested). A message of another layout (another frame
id or joint list, a serializer's trailing bytes, big endian) gives None: the caller reads it
the per-message way. Odometry of the wrong frames is another layout too, so the per-message
path refuses it with its reason.
"""

from __future__ import annotations

from functools import cache

from fwds_kinematics.state import ModelKind, RobotParams
from fwds_sim.wire import cdr
from fwds_sim.wire.decode import (
    CommandReading,
    JointReading,
    OdomReading,
    PostureReading,
    command_reading,
    joint_reading,
    odometry_reading,
    posture_reading,
)
from fwds_sim.wire.encode_cdr import (
    command_stencil,
    joint_states_layout,
    odometry_layout,
    posture_stencil,
)


@cache
def _odometry(robot_name: str) -> cdr.Stencil:
    # (x, y, qx, qy, qz, qw, vx, vy, yaw rate), as odometry_reading takes them.
    return cdr.Stencil(odometry_layout(robot_name), [
        ("position", 0), ("position", 1), *(("orientation", i) for i in range(4)),
        ("linear", 0), ("linear", 1), ("angular", 2)])


@cache
def _joints(model: ModelKind) -> cdr.Stencil:
    # The steering joint then the drive wheel: (phi, omega, wheel angle, wheel rate).
    return cdr.Stencil(joint_states_layout(model), [("position", 0), ("velocity", 0),
                                                    ("position", 1), ("velocity", 1)])


def read_odometry(raw: bytes, name: str) -> OdomReading | None:
    """``/<name>/odom``'s reading (:func:`~fwds_sim.wire.decode.parse_odometry`)."""
    found = _odometry(name).unpack(raw)
    return None if found is None else odometry_reading(found[0], found[1])


def read_joint_states(raw: bytes, model: ModelKind | None) -> JointReading | None:
    """Joint states' reading (:func:`~fwds_sim.wire.decode.parse_joint_states`) of a car of
    ``model`` (None: either)."""
    for each in ModelKind if model is None else (model,):
        found = _joints(each).unpack(raw)
        if found is not None:
            stamp_ns, (phi, omega, wheel_angle, wheel_rate) = found
            return joint_reading(stamp_ns, phi, omega, wheel_angle, wheel_rate)
    return None


def read_cmd_drive(raw: bytes, robot: RobotParams) -> CommandReading | None:
    """A drive command's reading (:func:`~fwds_sim.wire.decode.parse_cmd_drive`)."""
    found = command_stencil(robot.model).unpack(raw)
    if found is None:
        return None
    stamp_ns, (wheel_rate, omega) = found
    return command_reading(stamp_ns, wheel_rate, omega, robot)


def read_leader_posture(raw: bytes, wheelbase: float) -> PostureReading | None:
    """The leader posture's reading (:func:`~fwds_sim.wire.decode.parse_leader_posture`) of
    a leader of either model; ``wheelbase`` (m) is the leader's."""
    for model in ModelKind:
        found = posture_stencil(model).unpack(raw)
        if found is not None:
            stamp_ns, numbers = found
            return posture_reading(stamp_ns, numbers[:5], numbers[5:], wheelbase, model)
    return None
