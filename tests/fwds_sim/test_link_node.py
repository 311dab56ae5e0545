"""The posture link node over DDS, in a process of its own: parameters, the lockstep copies
(those of the link model, damaged where it says), its status, a bad posture, realtime delay."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from fwds_bringup.launch.params import link_parameters
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.link import CorruptionKind, InFlight, Jitter, JitterKind, Link, LinkSpec
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.qos import DATA_QOS
from fwds_sim.ros.spin import EXIT_BAD_PARAMETER
from fwds_sim.wire.contract import (
    LEADER_POSTURE_TOPIC,
    LinkKey,
    delivered_posture_topic,
    link_status_name,
    link_status_topic,
)
from fwds_sim.wire.damage import damage
from tests.support.ros_support import NodeProcess, Probe, RosDomain, at_least, statuses, values

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]  # each test: a few seconds
MODULE = "fwds_sim.link_node"
ROBOT = RobotParams(ModelKind.FWDS, 0.6, 0.05, Limits(3.0, 3.0, 1.5, 1.4))
DT = 0.01
TIMEOUT = 10.0
SPEC = LinkSpec(delay=0.03, jitter=Jitter(JitterKind.UNIFORM, 0.04, 0.04), loss=0.2,
                duplicate=0.3, reorder=0.3, reorder_delay=0.05, corrupt=0.2,
                corruption=CorruptionKind.BITS, seed=11)
STREAM = 1


def _parameters(spec: LinkSpec = SPEC, /, **changes: object) -> dict[str, object]:
    return {"robot": "f1", "mode": "lockstep", "dt": DT, "rate_hz": 100.0,
            "subscribers": [f"{delivered_posture_topic('f1')}=1", f"{link_status_topic('f1')}=1"],
            "publishers": [f"{LEADER_POSTURE_TOPIC}=1"], **link_parameters(spec),
            "stream": STREAM, "stale_timeout": 0.5, **changes}


class _Link:
    """A link process and the probe's side: postures in, copies and statuses out (raw)."""

    def __init__(self, probe: Probe, domain: RosDomain, folder: Path,
                 spec: LinkSpec = SPEC, **changes: object) -> None:
        self.process = NodeProcess(MODULE, "link_f1", _parameters(spec, **changes), domain,
                                   folder)
        self.probe = probe
        self.copies: list[tuple[int, bytes]] = []
        """Each copy's receive time (ns) and bytes."""
        self.statuses: list[Any] = probe.collect(DiagnosticArray, link_status_topic("f1"))
        probe.node.create_subscription(
            JointState, delivered_posture_topic("f1"),
            self._take_copy, DATA_QOS, raw=True)
        self.posture = probe.publisher(JointState, LEADER_POSTURE_TOPIC)

    def _take_copy(self, raw: bytes) -> None:
        self.copies.append((time.monotonic_ns(), raw))

    def start(self) -> None:
        self.probe.start("link_f1")
        self.probe.wait_for_subscribers(self.posture, 1)

    def send(self, stamp_ns: int) -> bytes:
        """Publish a leader posture stamped ``stamp_ns``; its bytes."""
        motion = LeaderMotion(Posture.of(0.01 * stamp_ns / 1e9, 1.0, 0.2, 0.1),
                              np.asarray(1.0), np.asarray(0.1), ROBOT.wheelbase)
        message = msgs.leader_posture(ROBOT, stamp_ns, motion, DriveInput.of(1.0, 0.1), 0.0)
        self.posture.publish(message)
        return bytes(serialize_message(message))

    def link_statuses(self) -> list[dict[str, str]]:
        return [values(s) for s in statuses(self.statuses, link_status_name("f1"))]


def _contents(raw: bytes) -> tuple[object, ...]:
    """A JointState's fields, NaN written as a string so that equal means equal."""
    msg = deserialize_message(raw, JointState)
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
            tuple(msg.name), *(tuple(repr(v) for v in values) for values in (
                msg.position, msg.velocity, msg.effort)))


def test_invalid_parameters_exit_2_naming_them(ros_domain: RosDomain, tmp_path: Path) -> None:
    cases: list[tuple[dict[str, object], str]] = [
        ({"link.loss": 1.5}, "link.loss"), ({"link.bursts": [0.1, 0.2]}, "link.bursts"),
        ({"link.outages": [1.0]}, "link.outages"), ({"link.corruption": "zap"},
                                                    "link.corruption"),
        ({"link.outages": [2.0, 1.0]}, "link.outages[0]"), ({"stream": -1}, "stream"),
        ({"link.jitter.kind": "cauchy"}, "link.jitter.kind"), ({"carries": "both"}, "carries")]
    links = [NodeProcess(MODULE, f"link{i}", _parameters(SPEC, **changes), ros_domain, tmp_path)
             for i, (changes, _) in enumerate(cases)]
    for link, (_, named) in zip(links, cases, strict=True):
        assert link.wait(TIMEOUT) == EXIT_BAD_PARAMETER
        assert f": {named}: expected " in link.output(), link.output()


def test_lockstep_delivers_each_step_the_copies_of_the_link_model_then_counts_them(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    link = _Link(probe, ros_domain, tmp_path)
    link.start()
    steps = 60
    model, in_flight = Link(SPEC, STREAM), InFlight(DT)
    sent: list[bytes] = []
    expected: list[bytes] = []
    for k in range(steps):
        sent.append(link.send(msgs.nanoseconds(k * DT)))
        in_flight.put(model.send(k * DT))
        due = in_flight.due(k)
        expected += [damage(sent[c.index], SPEC.corruption, c.damage) if c.corrupted
                     else sent[c.index] for c in due]
        assert probe.spin_until(at_least(link.statuses, k + 1), TIMEOUT)
        status = link.link_statuses()[k]
        assert int(status[LinkKey.DELIVERED_NOW]) == len(due)
        assert int(status[LinkKey.SENT]) == k + 1
    assert probe.spin_until(at_least(link.copies, len(expected)), TIMEOUT)
    # In order, damaged alike (as values: the padding bytes of rclpy's CDR are not set).
    assert [_contents(raw) for _, raw in link.copies] == [_contents(raw) for raw in expected]
    last = link.link_statuses()[-1]
    assert int(last[LinkKey.LOST]) > 0 and int(last[LinkKey.DUPLICATED]) > 0
    assert int(last[LinkKey.CORRUPTED]) > 0 and int(last[LinkKey.HELD_BACK]) > 0
    assert int(last[LinkKey.IN_FLIGHT]) == len(in_flight)


def test_a_posture_not_of_the_next_step_is_rejected_and_said(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    link = _Link(probe, ros_domain, tmp_path, LinkSpec(seed=1))
    link.start()
    link.send(msgs.nanoseconds(5 * DT))  # step 0 is due
    assert probe.spin_until(lambda: len(link.link_statuses()) >= 1, TIMEOUT)
    status = link.link_statuses()[0]
    assert status[LinkKey.REJECTED] == "1" and status["rejected.wrong_stamp"] == "1"
    link.send(0)
    assert probe.spin_until(at_least(link.copies, 1), TIMEOUT)
    assert link.process.process.poll() is None


def test_in_realtime_each_copy_comes_its_delay_later_on_the_wall_clock(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    delay = 0.15
    link = _Link(probe, ros_domain, tmp_path, LinkSpec(delay=delay, seed=1), mode="realtime")
    now_ns = probe.node.get_clock().now().nanoseconds
    probe.start("link_f1", stamp_ns=now_ns)
    probe.wait_for_subscribers(link.posture, 1)
    sent = []
    for _ in range(10):
        sent.append(time.monotonic_ns())
        link.send(probe.node.get_clock().now().nanoseconds)
        probe.spin_for(0.02)
    assert probe.spin_until(at_least(link.copies, 10), TIMEOUT)
    lags = [(received - at) / 1e9 for (received, _), at in zip(link.copies, sent, strict=True)]
    assert all(delay <= lag < delay + 0.03 for lag in lags), lags
