"""The ``/diagnostics`` codec: the bytes rosbags and rclpy write, read back, and damage refused."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from rclpy.serialization import serialize_message

from fwds_bringup.bag.format import ROSBAGS_KIT, TYPESTORE, diagnostics, serialize
from fwds_kinematics.state import Posture
from fwds_sim.ros import messages as msgs
from fwds_sim.wire.contract import DIAGNOSTIC_ARRAY_TYPE, Mode, link_status_name
from fwds_sim.wire.errors import BadMessageError, RejectReason
from fwds_sim.wire.kit import MessageKit
from fwds_sim.wire.status import (
    WARN,
    CarStatus,
    ControllerStatus,
    DriverStatus,
    LinkStatus,
    StatusFields,
    car_fields,
    car_status_cdr,
    controller_fields,
    controller_status_cdr,
    diagnostic_array_cdr,
    diagnostic_array_message,
    diagnostic_status_message,
    driver_fields,
    driver_status_cdr,
    link_fields,
    parse_diagnostic_array,
    parse_link_status,
)
from tests.support.cdr_support import assert_rclpy_bytes_but_for_padding

STAMPS = [0, 10_000_000, 1_999_999_999, 1_765_000_000_123_456_789]

_CONTROLLER = ControllerStatus(
    "follower1", 0.123456789, -0.0012345, Posture.of(1.2345678, 2.3456, 0.3, 0.1),
    Posture.of(1.1, 2.2, 0.31, 0.11), Mode.TRACKING, 3, True, False, False, False, False,
    {RejectReason.NOT_FINITE: 2, RejectReason.WRONG_STAMP: 1})
_CARS = [CarStatus("leader", True, 2, False), CarStatus("f_ü", False, 0, True, timed_out=True)]
_DRIVER = DriverStatus("leader", saturated=True, jammed=False,
                       rejected={RejectReason.MALFORMED: 4})

# Each array's statuses as fields, from which both paths start: the bytes, and the message.
ARRAYS: dict[str, list[StatusFields]] = {
    "one controller": [controller_fields(_CONTROLLER)],
    "cars": [car_fields(car) for car in _CARS],
    "driver": [driver_fields(_DRIVER)],
    "none": [],
}


def _message(kit: MessageKit, stamp: int, kind: str) -> Any:
    return diagnostic_array_message(kit, stamp, [diagnostic_status_message(kit, fields)
                                                 for fields in ARRAYS[kind]])


def _fields(kind: str) -> list[StatusFields]:
    return ARRAYS[kind]


@pytest.mark.parametrize("kind", ARRAYS)
@pytest.mark.parametrize("stamp", STAMPS)
def test_the_bytes_are_those_rosbags_serializes_the_message_to(kind: str, stamp: int) -> None:
    assert diagnostic_array_cdr(stamp, _fields(kind)) == serialize(
        _message(ROSBAGS_KIT, stamp, kind))


@pytest.mark.parametrize("kind", ARRAYS)
def test_the_bytes_are_rclpys_but_for_the_padding_rclpy_leaves_uninitialised(kind: str) -> None:
    stamp = STAMPS[2]
    theirs, ours = serialize_message(_message(msgs.KIT, stamp, kind)), diagnostic_array_cdr(
        stamp, _fields(kind))
    assert_rclpy_bytes_but_for_padding(theirs, ours, 4)
    assert parse_diagnostic_array(theirs) == (stamp, _fields(kind))


@pytest.mark.parametrize("kind", ARRAYS)
def test_reading_gives_back_the_stamp_and_the_fields_written(kind: str) -> None:
    for stamp in STAMPS:
        assert parse_diagnostic_array(diagnostic_array_cdr(stamp, _fields(kind))) == (
            stamp, _fields(kind))


def test_reading_agrees_with_rosbags_on_every_field() -> None:
    raw = diagnostic_array_cdr(STAMPS[3], _fields("cars"))
    theirs: Any = TYPESTORE.deserialize_cdr(raw, DIAGNOSTIC_ARRAY_TYPE)
    stamp, ours = parse_diagnostic_array(raw)
    assert stamp == theirs.header.stamp.sec * 10**9 + theirs.header.stamp.nanosec
    assert [(s.level, s.name, s.message, s.hardware_id, list(s.values)) for s in ours] == [
        (s.level, s.name, s.message, s.hardware_id, [(kv.key, kv.value) for kv in s.values])
        for s in theirs.status]


def test_a_payload_cut_anywhere_is_refused_as_malformed() -> None:
    raw = diagnostic_array_cdr(STAMPS[1], _fields("one controller"))
    for end in range(len(raw) - 1):
        with pytest.raises(BadMessageError) as caught:
            parse_diagnostic_array(raw[:end])
        assert caught.value.reason is RejectReason.MALFORMED


def test_a_string_without_its_nul_or_trailing_bytes_are_refused() -> None:
    raw = bytearray(diagnostic_array_cdr(STAMPS[1], _fields("driver")))
    with pytest.raises(BadMessageError, match="bytes after"):
        parse_diagnostic_array(bytes(raw) + bytes(8))
    raw[-1] = ord("x")  # the last value's NUL
    with pytest.raises(BadMessageError, match="NUL"):
        parse_diagnostic_array(bytes(raw))


def test_a_big_endian_payload_is_refused_directly_and_read_through_rosbags() -> None:
    message = _message(ROSBAGS_KIT, STAMPS[2], "cars")
    big = bytes(TYPESTORE.serialize_cdr(message, DIAGNOSTIC_ARRAY_TYPE, little_endian=False))
    with pytest.raises(BadMessageError, match="little endian"):
        parse_diagnostic_array(big)
    assert diagnostics(big) == (STAMPS[2], _fields("cars"))
    with pytest.raises(BadMessageError):
        diagnostics(big[:20])


def test_a_link_status_reads_back_as_written_and_warns_once_the_link_lost_anything() -> None:
    status = LinkStatus("follower1", 2, 100, 90, 7, 3, 4, 5, 6, 1,
                        {RejectReason.WRONG_STAMP: 1})
    name = link_status_name("follower1")
    stamp, (fields,) = parse_diagnostic_array(diagnostic_array_cdr(
        STAMPS[1], [link_fields(status, name)]))
    assert (stamp, parse_link_status(fields)) == (STAMPS[1], status)
    assert (fields.name, fields.level, fields.message) == (name, WARN, "90 of 100 delivered")
    clean = LinkStatus("follower1", 1, 10, 10, 0, 0, 2, 0, 0, 0)
    assert link_fields(clean, "l").level == 0
    broken = link_fields(clean, "l")
    with pytest.raises(BadMessageError, match="delivered_now"):
        parse_link_status(StatusFields(broken.level, broken.name, broken.message,
                                       broken.hardware_id, list(broken.values)[1:]))


@pytest.mark.parametrize("status", [
    ControllerStatus("f1", 0.1, -0.2, Posture.of(1.0, 2.0, 3.0, 0.1),
                     Posture.of(0.0, 0.0, 0.0, 0.0), "tracking", 2, True, False, False, False,
                     False, {RejectReason.FOREIGN_PUBLISHER: 3}, 0.01),
    CarStatus("f1", True, 1, False),
    DriverStatus("leader", False, False),
], ids=["controller", "car", "driver"])
def test_a_status_is_the_diagnostic_array_rosbags_writes(status: Any) -> None:
    array: dict[type, tuple[Callable[..., bytes], Callable[..., StatusFields]]] = {
             ControllerStatus: (controller_status_cdr, controller_fields),
             CarStatus: (car_status_cdr, car_fields),
             DriverStatus: (driver_status_cdr, driver_fields)}
    ours, fields = array[type(status)]
    assert ours(1_500_000_000, status) == serialize(diagnostic_array_message(
        ROSBAGS_KIT, 1_500_000_000, [diagnostic_status_message(ROSBAGS_KIT, fields(status))]))
