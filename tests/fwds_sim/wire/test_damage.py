"""A corrupted leader posture or drive command: every damaged copy still deserializes and is
refused by the receiver's own validation (the controller's, the car's), for the reason its
kind says, and only the chosen bytes change."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.link import CorruptionKind
from fwds_kinematics.state import DriveInput, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.wire.damage import damage
from fwds_sim.wire.errors import BadMessageError, RejectReason

SEEDS = range(300)
REASON = {CorruptionKind.NAN: RejectReason.NOT_FINITE,
          CorruptionKind.BITS: RejectReason.MISSING_JOINT}


@pytest.fixture(scope="module", params=[ModelKind.FWDS, ModelKind.CONVENTIONAL])
def posture(request: pytest.FixtureRequest) -> bytes:
    robot = RobotParams(request.param, 0.5, 0.05)
    motion = LeaderMotion(Posture.of(1.0, -2.0, 0.3, 0.2), np.asarray(1.2), np.asarray(0.1),
                          robot.wheelbase, robot.model)
    return bytes(serialize_message(msgs.leader_posture(robot, 1_500_000_000, motion,
                                                       DriveInput.of(1.2, 0.1), 4.0)))


def test_the_undamaged_posture_is_taken(posture: bytes) -> None:
    reading = msgs.parse_leader_posture(deserialize_message(posture, JointState), 0.5)
    assert reading.stamp_ns == 1_500_000_000


@pytest.mark.parametrize("kind", list(CorruptionKind))
def test_every_damaged_copy_deserializes_and_is_refused_for_its_kinds_reason(
        posture: bytes, kind: CorruptionKind) -> None:
    for seed in SEEDS:
        damaged = damage(posture, kind, seed)
        message = deserialize_message(damaged, JointState)  # the node's subscription does this
        with pytest.raises(BadMessageError) as caught:
            msgs.parse_leader_posture(message, 0.5)
        assert caught.value.reason is REASON[kind], (seed, caught.value)


def test_bits_flip_one_bit_and_nan_replaces_one_value(posture: bytes) -> None:
    for seed in SEEDS:
        flipped = damage(posture, CorruptionKind.BITS, seed)
        changed = [a ^ b for a, b in zip(posture, flipped, strict=True) if a != b]
        assert len(changed) == 1 and bin(changed[0]).count("1") == 1
        nan = damage(posture, CorruptionKind.NAN, seed)
        spans = [i for i, (a, b) in enumerate(zip(posture, nan, strict=True)) if a != b]
        assert spans and spans[-1] - spans[0] < 8


def test_the_seed_chooses_where_and_the_same_seed_the_same_place(posture: bytes) -> None:
    # Ten values to set to NaN; a bit among the names' characters.
    for kind, places in ((CorruptionKind.NAN, 10), (CorruptionKind.BITS, 100)):
        assert damage(posture, kind, 5) == damage(posture, kind, 5)
        assert len({damage(posture, kind, seed) for seed in SEEDS}) >= places


def test_a_message_that_is_not_little_endian_cdr_is_refused(posture: bytes) -> None:
    with pytest.raises(ValueError, match="little-endian"):
        damage(b"\x00\x00" + posture[2:], CorruptionKind.NAN, 1)


@pytest.mark.parametrize("model", [ModelKind.FWDS, ModelKind.CONVENTIONAL])
@pytest.mark.parametrize("kind", list(CorruptionKind))
def test_every_damaged_command_is_refused_by_the_car_for_its_kinds_reason(
        model: ModelKind, kind: CorruptionKind) -> None:
    robot = RobotParams(model, 0.5, 0.05)
    command = bytes(serialize_message(msgs.cmd_drive(robot, 10_000_000,
                                                     DriveInput.of(0.8, -0.3))))
    assert msgs.parse_cmd_drive(deserialize_message(command, JointState), robot).stamp_ns == (
        10_000_000)
    for seed in SEEDS:
        message = deserialize_message(damage(command, kind, seed), JointState)
        with pytest.raises(BadMessageError) as caught:
            msgs.parse_cmd_drive(message, robot)
        assert caught.value.reason is REASON[kind], (seed, caught.value)
