"""The leader driver over DDS, in a process of its own: parameters, the lockstep answer (equal
to leader.drive), its wait for the leader's state and the clock, markers from the followers'
statuses; realtime answers and markers."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from fwds_kinematics.leader import Circle, Profile, Straight, Turn, drive
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.qos import CLOCK_QOS
from fwds_sim.ros.spin import EXIT_BAD_PARAMETER
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    ControllerKey,
    DriverKey,
    Mode,
    cmd_drive_topic,
    controller_state_topic,
    driver_status_name,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.controller_state import INDEX, controller_state_payloads, state_values
from tests.support.ros_support import NodeProcess, Probe, RosDomain, at_least, statuses, values

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]  # each test: a few seconds
MODULE = "fwds_sim.leader_node"
LEADER = RobotParams(ModelKind.FWDS, 0.5, 0.05, Limits(3.0, 3.0, 1.5, 1.4))
FOLLOWER = RobotParams(ModelKind.CONVENTIONAL, 0.4, 0.08)
PROFILE = Profile((Straight(0.5, 0.01), Circle(1.0, 5.0, Turn.RIGHT)))
DT = 0.01
TIMEOUT = 10.0


def _parameters(**changes: object) -> dict[str, object]:
    limits = LEADER.limits
    return {"robot": "lead", "mode": "lockstep", "dt": DT, "rate_hz": 50.0,
            "subscribers": [f"{cmd_drive_topic('lead')}=1", f"{LEADER_POSTURE_TOPIC}=1",
                            f"{MARKERS_TOPIC}=1"],
            # The probe's leader state, f1's controller state and the clock. (Realtime has no
            # /clock: the entry is dropped there.)
            "publishers": [f"{odom_topic('lead')}=1", f"{joint_states_topic('lead')}=1",
                           f"{controller_state_topic('f1')}=1",
                           *([f"{CLOCK_TOPIC}=1"] if changes.get("mode") != "realtime" else [])],
            "model": "fwds", "wheelbase": LEADER.wheelbase, "wheel_radius": LEADER.wheel_radius,
            "limits.max_speed": limits.max_speed, "limits.max_steer_rate": limits.max_steer_rate,
            "limits.max_steer": limits.max_steer, "limits.jam_angle": limits.jam_angle,
            "profile.kind": ["straight", "circle"], "profile.duration": [0.01, math.inf],
            "profile.nu": [0.0, 0.0], "profile.omega": [0.0, 0.0],
            "profile.speed": [0.5, 1.0], "profile.radius": [0.0, 5.0],
            "profile.turn": ["", "right"], "profile.period": [0.0, 0.0],
            "robots": ["lead", "f1"], "wheelbases": [LEADER.wheelbase, FOLLOWER.wheelbase],
            "marker_period": 0.02, **changes}


class _Driver:
    """A leader driver process and the probe's side: cars' states in, answers out."""

    def __init__(self, probe: Probe, domain: RosDomain, folder: Path, **changes: object) -> None:
        self.process = NodeProcess(MODULE, "leader_driver", _parameters(**changes), domain,
                                   folder)
        self.probe = probe
        self.commands: list[Any] = probe.collect(JointState, cmd_drive_topic("lead"))
        # An infinite requested deadline matches the realtime driver's offered one.
        self.postures: list[Any] = probe.collect(JointState, LEADER_POSTURE_TOPIC)
        self.markers: list[Any] = probe.collect(MarkerArray, MARKERS_TOPIC)
        self.odom = probe.publisher(Odometry, odom_topic("lead"))
        self.joints = probe.publisher(JointState, joint_states_topic("lead"))
        self.follower_state = probe.publisher(JointState, controller_state_topic("f1"))
        self.publishers = [self.odom, self.joints, self.follower_state]
        if changes.get("mode") != "realtime":
            self.clock_pub = probe.publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
            self.publishers.append(self.clock_pub)

    def start(self) -> None:
        self.probe.start("leader_driver")
        for publisher in self.publishers:
            self.probe.wait_for_subscribers(publisher, 1)

    def state(self, stamp_ns: int, posture: Posture, wheel_angle: float = 0.0) -> None:
        state = msgs.CarState(posture, DriveInput.of(0.0, 0.0), False, wheel_angle)
        self.odom.publish(msgs.odometry("lead", LEADER, stamp_ns, state))
        self.joints.publish(msgs.joint_states(LEADER, stamp_ns, state))

    def clock(self, stamp_ns: int) -> None:
        self.clock_pub.publish(msgs.clock(stamp_ns))

    def status(self, stamp_ns: int, state: Posture, target: tuple[float, float],
               damaged: bool = False) -> None:
        """f1's controller state: its state and its target (``damaged``: a mode that is not
        one)."""
        status = msgs.ControllerStatus("f1", 0.1, 0.0, Posture.of(*target, 0.0, 0.0), state,
                                       Mode.TRACKING, 0, False, False, False, False, False)
        values = state_values(status)
        if damaged:
            values[INDEX[ControllerKey.MODE]] = 9.0
        (raw,) = controller_state_payloads(np.array([stamp_ns]), np.array([values]))
        self.follower_state.publish(raw)


def test_an_invalid_profile_exits_2_naming_the_parameter(
        ros_domain: RosDomain, tmp_path: Path) -> None:
    cases: list[tuple[dict[str, object], str]] = [
        ({"profile.nu": [0.0]}, "profile.nu"),
        ({"profile.kind": ["straight", "spiral"]}, "profile.kind"),
        ({"robots": ["f1", "f2"]}, "robots"),
        ({"engine": "jax"}, "engine"),
        # It does not subscribe the followers' odometry (the markers take their states).
        ({"publishers": [f"{odom_topic('f1')}=1"]}, "publishers")]
    drivers = [NodeProcess(MODULE, f"leader_driver{i}", _parameters(**changes), ros_domain,
                           tmp_path) for i, (changes, _) in enumerate(cases)]
    for driver, (_, named) in zip(drivers, cases, strict=True):
        assert driver.wait(TIMEOUT) == EXIT_BAD_PARAMETER
        assert f": {named}: expected " in driver.output()


def test_lockstep_answers_each_step_with_leader_drive_once_its_state_and_the_clock_are_in(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    driver = _Driver(probe, ros_domain, tmp_path)
    driver.start()
    leader = [Posture.of(1.0, 2.0, 0.5, 0.1), Posture.of(1.01, 2.0, 0.5 - 2 * math.pi, -0.2)]
    for k, posture in enumerate(leader):
        stamp_ns = msgs.nanoseconds(k * DT)
        driver.state(stamp_ns, posture, wheel_angle=3.0 * k)
        probe.spin_for(0.2)
        assert len(driver.commands) == k  # still waiting for the clock of step k
        driver.clock(stamp_ns)
        assert probe.spin_until(at_least(driver.commands, k + 1), TIMEOUT)
        assert probe.spin_until(at_least(driver.postures, k + 1), TIMEOUT)
        # The command depends on phi (exact in joint states) and t only.
        expected = drive(PROFILE, LEADER, posture, k * DT, DT)
        command = msgs.parse_cmd_drive(driver.commands[k], LEADER)
        assert command.stamp_ns == stamp_ns
        assert float(command.command.omega) == float(expected.command.omega)
        assert driver.commands[k].velocity[0] == float(expected.command.nu) / LEADER.wheel_radius
        broadcast = msgs.parse_leader_posture(driver.postures[k], LEADER.wheelbase)
        assert broadcast.stamp_ns == stamp_ns
        assert (float(broadcast.motion.posture.x), float(broadcast.motion.posture.phi)) == (
            float(posture.x), float(posture.phi))
        assert float(broadcast.motion.speed) == pytest.approx(float(expected.motion.speed),
                                                              rel=1e-15)
        assert broadcast.wheel_angle == 3.0 * k
    # The heading is continued from the last state, not wrapped by the quaternion.
    assert msgs.parse_leader_posture(driver.postures[1], 0.5).motion.posture.theta == (
        pytest.approx(0.5, abs=1e-14))
    assert float(expected.command.nu) == 1.0  # step 1 is on the circle (after 0.01 s)


def test_lockstep_markers_wait_for_the_followers_statuses_and_show_their_states_and_targets(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    driver = _Driver(probe, ros_domain, tmp_path)
    driver.start()
    driver.state(0, Posture.of(1.0, 2.0, 0.5, 0.1))
    driver.clock(0)
    assert probe.spin_until(lambda: len(driver.commands) == 1, TIMEOUT)
    probe.spin_for(0.2)
    assert driver.markers == []
    driver.status(0, Posture.of(-3.0, 4.0, 0.0, 0.0), (7.0, 8.0))
    assert probe.spin_until(lambda: len(driver.markers) == 1, TIMEOUT)
    shown = {(m.ns, m.id): m for m in driver.markers[0].markers}
    assert set(shown) == {("lead", 0), ("lead", 1), ("lead", 2),
                          ("f1", 0), ("f1", 1), ("f1", 2), ("f1", 3)}
    assert (shown["f1", 3].pose.position.x, shown["f1", 3].pose.position.y) == (7.0, 8.0)
    assert (shown["f1", 0].pose.position.x, shown["f1", 0].pose.position.y) == (-3.0, 4.0)
    assert shown["lead", 0].pose.position.x == 1.0
    driver.status(msgs.nanoseconds(DT), Posture.of(9.0, 9.0, 0.0, 0.0), (9.0, 9.0))
    probe.spin_for(0.2)
    assert len(driver.markers) == 1  # step 1 is no marker step: its statuses are skipped


def test_realtime_markers_read_the_newest_status_at_their_tick_and_reject_a_damaged_one(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    driver = _Driver(probe, ros_domain, tmp_path, mode="realtime", marker_period=0.1)
    diagnostics = probe.collect(DiagnosticArray, DIAGNOSTICS_TOPIC)
    clock = probe.node.get_clock()
    driver.start()
    driver.state(clock.now().nanoseconds, Posture.of(0.0, 0.0, 0.0, 0.0))
    driver.status(clock.now().nanoseconds, Posture.of(-1.0, 0.0, 0.0, 0.0), (-0.5, 0.0),
                  damaged=True)

    def rejected() -> list[str]:
        return [values(s)[DriverKey.REJECTED]
                for s in statuses(diagnostics, driver_status_name("lead"))]

    assert probe.spin_until(lambda: "1" in rejected(), TIMEOUT), rejected()
    assert driver.markers == []  # no follower's state read yet: nothing to draw
    driver.status(clock.now().nanoseconds, Posture.of(-1.0, 0.0, 0.0, 0.0), (-0.5, 0.0))
    assert probe.spin_until(lambda: len(driver.markers) > 0, TIMEOUT)
    assert rejected()[-1] == "1"


def test_realtime_answers_each_leader_state_and_draws_markers_on_a_timer(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    driver = _Driver(probe, ros_domain, tmp_path, mode="realtime", marker_period=0.05)
    clock = probe.node.get_clock()
    driver.start()
    stamps = []
    for i in range(20):
        stamps.append(clock.now().nanoseconds)
        driver.state(stamps[-1], Posture.of(0.01 * i, 0.0, 0.0, 0.0))
        driver.status(stamps[-1], Posture.of(-1.0, 0.0, 0.0, 0.0), (-0.5, 0.0))
        probe.spin_for(0.02)
    assert probe.spin_until(lambda: len(driver.postures) == len(stamps), TIMEOUT)
    assert [msgs.from_time(m.header.stamp) for m in driver.commands] == stamps
    assert len(driver.markers) >= 4  # 0.4 s at one array every 0.05 s
    stale = clock.now().nanoseconds - 2 * 10**9
    driver.state(stale, Posture.of(0.0, 0.0, 0.0, 0.0))
    probe.spin_for(0.2)
    assert len(driver.commands) == len(stamps)  # older than stale_timeout: rejected
