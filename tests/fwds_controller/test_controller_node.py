"""The follower controller over DDS, in a process of its own: parameters, the lockstep answer
(equal to follower.start / follower.control), bad inputs, realtime stale input."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from fwds_kinematics.controllers import ControllerName, FrontPointGains
from fwds_kinematics.follower import ControllerSpec, FollowerSpec, control, start
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.reference import ReferenceKind
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.qos import DATA_QOS, deadline_qos
from fwds_sim.ros.spin import EXIT_BAD_PARAMETER
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    ControllerKey,
    Mode,
    cmd_drive_topic,
    controller_state_topic,
    controller_status_name,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.controller_state import ControllerState
from tests.support.ros_support import (
    NodeProcess,
    Probe,
    RosDomain,
    at_least,
    controller_state,
    statuses,
    values,
)

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]  # each test: a few seconds
MODULE = "fwds_controller.controller_node"
ROBOT = RobotParams(ModelKind.FWDS, 0.5, 0.05, Limits(3.0, 3.0, 1.5, 1.4))
GAINS = FrontPointGains(k_x=1.5, k_y=4.0, k_psi=3.0)
SPEC = FollowerSpec("f1", ROBOT, Slot(1.9, math.radians(-45.0)),
                    ControllerSpec(ControllerName.FRONT_POINT, GAINS, ReferenceKind.FEASIBLE))
LEADER_WHEELBASE = 0.6
DT = 0.01
TIMEOUT = 10.0
STALE_TIMEOUT = 0.3


def _parameters(**changes: object) -> dict[str, object]:
    limits = ROBOT.limits
    return {"robot": "f1", "mode": "lockstep", "dt": DT, "rate_hz": 50.0,
            "subscribers": [f"{cmd_drive_topic('f1')}=1", f"{controller_state_topic('f1')}=1",
                            f"{DIAGNOSTICS_TOPIC}=1"],
            "publishers": [f"{LEADER_POSTURE_TOPIC}=1", f"{odom_topic('f1')}=1",
                           f"{joint_states_topic('f1')}=1"],
            "model": "fwds", "wheelbase": ROBOT.wheelbase, "wheel_radius": ROBOT.wheel_radius,
            "limits.max_speed": limits.max_speed, "limits.max_steer_rate": limits.max_steer_rate,
            "limits.max_steer": limits.max_steer, "limits.jam_angle": limits.jam_angle,
            "leader": "lead", "followable": ["lead"], "followable_wheelbases": [LEADER_WHEELBASE],
            "slot.distance": 1.9, "slot.bearing": math.radians(-45.0),
            "controller": "front_point", "reference": "feasible", "gains.k_x": GAINS.k_x,
            "gains.k_y": GAINS.k_y, "gains.k_psi": GAINS.k_psi, "control_dt": DT,
            "divergence_distance": 50.0, "stale_timeout": STALE_TIMEOUT, "max_decel": 10.0,
            **changes}


class _Controller:
    """A controller process and the probe's side: posture and car state in, commands out."""

    def __init__(self, probe: Probe, domain: RosDomain, folder: Path, **changes: object) -> None:
        self.process = NodeProcess(MODULE, "controller_f1", _parameters(**changes), domain,
                                   folder)
        self.probe = probe
        self.commands: list[Any] = probe.collect(JointState, cmd_drive_topic("f1"))
        self.diagnostics: list[Any] = probe.collect(DiagnosticArray, DIAGNOSTICS_TOPIC)
        self.states: list[Any] = probe.collect(JointState, controller_state_topic("f1"))
        # The controller requests a deadline in realtime: the posture must offer one as short.
        qos = deadline_qos(STALE_TIMEOUT) if changes.get("mode") == "realtime" else DATA_QOS
        self.posture = probe.publisher(JointState, LEADER_POSTURE_TOPIC, qos)
        self.odom = probe.publisher(Odometry, odom_topic("f1"))
        self.joints = probe.publisher(JointState, joint_states_topic("f1"))

    def start(self) -> None:
        self.probe.start("controller_f1")
        for publisher in (self.posture, self.odom, self.joints):
            self.probe.wait_for_subscribers(publisher, 1)

    def send(self, stamp_ns: int, leader: LeaderMotion, own: Posture,
             held: DriveInput | None = None) -> tuple[Any, Any, Any]:
        """Publish the triple; the messages sent."""
        state = msgs.CarState(own, held or DriveInput.of(0.0, 0.0), False, 0.0)
        sent = (msgs.leader_posture(ROBOT, stamp_ns, leader, DriveInput.of(leader.speed,
                                                                           leader.omega), 0.0),
                msgs.odometry("f1", ROBOT, stamp_ns, state),
                msgs.joint_states(ROBOT, stamp_ns, state))
        for publisher, msg in zip((self.posture, self.odom, self.joints), sent, strict=True):
            publisher.publish(msg)
        return sent

    def statuses(self) -> list[Any]:
        return list(statuses(self.diagnostics, controller_status_name("f1")))

    def state(self, k: int) -> ControllerState:
        return controller_state(self.states[k])


def _decoded(sent: tuple[Any, Any, Any]) -> tuple[LeaderMotion, Posture]:
    """The inputs as the controller decodes them."""
    posture, odom, joints = sent
    return (msgs.parse_leader_posture(posture, LEADER_WHEELBASE).motion,
            msgs.car_posture(msgs.parse_odometry(odom, "f1"),
                             msgs.parse_joint_states(joints, ModelKind.FWDS)))


def _leader(x: float, speed: float = 1.0) -> LeaderMotion:
    return LeaderMotion(Posture.of(x, 1.0, 0.4, 0.1), np.asarray(speed), np.asarray(0.05),
                        LEADER_WHEELBASE)


def test_invalid_parameters_exit_2_naming_them(ros_domain: RosDomain, tmp_path: Path) -> None:
    cases: list[tuple[dict[str, object], str]] = [
        ({"gains.k_x": -1.0}, "gains.k_x"), ({"control_dt": 0.015}, "control_dt"),
        ({"gains.k1": 2.0}, "gains.k1"), ({"controller": "pid"}, "controller"),
        ({"leader": "f1"}, "leader"), ({"publishers": ["/f2/odom=1"]}, "publishers"),
        ({"followable": ["f1"]}, "followable"), ({"follows": "f9"}, "follows")]
    controllers = [NodeProcess(MODULE, f"controller{i}", _parameters(**changes), ros_domain,
                               tmp_path) for i, (changes, _) in enumerate(cases)]
    for controller, (_, named) in zip(controllers, cases, strict=True):
        assert controller.wait(TIMEOUT) == EXIT_BAD_PARAMETER
        assert f": {named}: expected " in controller.output()


def test_lockstep_answers_a_triple_with_the_command_of_follower_control(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    controller = _Controller(probe, ros_domain, tmp_path)
    controller.start()
    own = [Posture.of(-0.5, 0.2, 0.1, 0.3), Posture.of(-0.49, 0.2, 0.1, 0.31)]
    memory = None
    for k, posture in enumerate(own):
        sent = controller.send(msgs.nanoseconds(k * DT), _leader(1.0 + 0.01 * k), posture)
        assert probe.spin_until(at_least(controller.commands, k + 1), TIMEOUT)
        motion, seen = _decoded(sent)
        memory = start(SPEC, motion, seen) if memory is None else memory
        expected, memory, report = control(SPEC, memory, motion, seen, DT, 50.0)
        command = msgs.parse_cmd_drive(controller.commands[k], ROBOT)
        assert command.stamp_ns == msgs.nanoseconds(k * DT)
        assert controller.commands[k].velocity[0] == float(expected.nu) / ROBOT.wheel_radius
        assert float(command.command.omega) == float(expected.omega)
        assert probe.spin_until(at_least(controller.states, k + 1), TIMEOUT)
        state = controller.state(k)
        assert state.stamp_ns == command.stamp_ns
        assert state.position_error == float(report.position_error)
        assert state.mode == Mode.TRACKING
    assert float(expected.nu) != 0.0


def test_an_input_with_a_wrong_stamp_or_a_nan_is_rejected_and_counted(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    controller = _Controller(probe, ros_domain, tmp_path)
    controller.start()
    controller.send(0, _leader(1.0), Posture.of(-0.5, 0.2, 0.1, 0.3))
    assert probe.spin_until(at_least(controller.commands, 1), TIMEOUT)
    controller.send(msgs.nanoseconds(2 * DT), _leader(1.0), Posture.of(-0.5, 0.2, 0.1, 0.3))
    bad = msgs.leader_posture(ROBOT, msgs.nanoseconds(DT), _leader(math.nan),
                              DriveInput.of(1.0, 0.0), 0.0)
    controller.posture.publish(bad)

    def counted() -> bool:
        return any(values(s)[ControllerKey.REJECTED] == "4" for s in controller.statuses())

    assert probe.spin_until(counted, TIMEOUT), [values(s) for s in controller.statuses()]
    last = values(controller.statuses()[-1])
    assert (last["rejected.wrong_stamp"], last["rejected.not_finite"]) == ("3", "1")
    assert len(controller.commands) == 1
    controller.send(msgs.nanoseconds(DT), _leader(1.01), Posture.of(-0.49, 0.2, 0.1, 0.3))
    assert probe.spin_until(at_least(controller.commands, 2), TIMEOUT)


def test_a_silent_leader_in_realtime_is_stale_input_a_stop_and_a_resume(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    controller = _Controller(probe, ros_domain, tmp_path, mode="realtime")
    controller.start()
    clock = probe.node.get_clock()
    posture = Posture.of(-1.0, 0.0, 0.0, 0.0)

    def drive_for(seconds: float, leader_speaks: bool) -> None:
        end = clock.now().nanoseconds + seconds * 1e9
        while clock.now().nanoseconds < end:
            now = clock.now().nanoseconds
            state = msgs.CarState(posture, DriveInput.of(0.0, 0.0), False, 0.0)
            controller.odom.publish(msgs.odometry("f1", ROBOT, now, state))
            controller.joints.publish(msgs.joint_states(ROBOT, now, state))
            if leader_speaks:
                controller.posture.publish(msgs.leader_posture(
                    ROBOT, now, _leader(1.5), DriveInput.of(1.0, 0.05), 0.0))
            probe.spin_for(0.02)

    def mode() -> str:
        return values(controller.statuses()[-1])[ControllerKey.MODE]

    drive_for(0.5, leader_speaks=True)
    assert mode() == Mode.TRACKING
    nu = msgs.parse_cmd_drive(controller.commands[-1], ROBOT).command.nu
    assert float(nu) > 1.0  # 2.5 m behind its target: it hurries
    silent_from, before = clock.now().nanoseconds, len(controller.commands)
    drive_for(STALE_TIMEOUT + 0.3, leader_speaks=False)
    stale = [i for i, s in enumerate(controller.statuses())
             if values(s)[ControllerKey.MODE] == Mode.STALE_INPUT]
    assert stale, [values(s)[ControllerKey.MODE] for s in controller.statuses()]
    first_stale = msgs.from_time(next(a.header.stamp for a in controller.diagnostics
                                      if any(values(s)[ControllerKey.MODE] == Mode.STALE_INPUT
                                             for s in a.status)))
    assert (first_stale - silent_from) / 1e9 < STALE_TIMEOUT + 0.1
    stopping = [msgs.parse_cmd_drive(m, ROBOT).command for m in controller.commands[before:]]
    speeds = [float(c.nu) for c in stopping]
    assert speeds[-1] == 0.0 and all(float(c.omega) == 0.0 for c in stopping[-5:])
    # Never faster again, and at 10 m/s^2, 50 Hz at most 0.2 m/s less per command.
    drops = np.diff(speeds)
    assert np.all(drops <= 0.0) and np.all(drops >= -0.2 - 1e-9)
    drive_for(0.2, leader_speaks=True)
    assert mode() == Mode.TRACKING
    assert float(msgs.parse_cmd_drive(controller.commands[-1], ROBOT).command.nu) > 0.0
    # A state with each command; a status at most every 100 ms but on a change of health.
    assert probe.spin_until(lambda: len(controller.states) == len(controller.commands), TIMEOUT)
    sent = [(msgs.from_time(a.header.stamp), s.level, values(s)[ControllerKey.MODE])
            for a in controller.diagnostics for s in a.status]
    assert 3 * len(sent) < len(controller.states)
    assert all(t1 - t0 >= 100_000_000 for (t0, *h0), (t1, *h1) in itertools.pairwise(sent)
               if h0 == h1)
    assert controller.process.stop() == 0
    output = controller.process.output()
    assert "deadline missed" in output  # the QoS event fired, not only the stamp check
    assert "spinning with the EventsExecutor" in output


def test_in_realtime_a_duplicate_or_overtaken_posture_is_dropped_and_counted(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    controller = _Controller(probe, ros_domain, tmp_path, mode="realtime")
    controller.start()
    clock = probe.node.get_clock()
    state = msgs.CarState(Posture.of(-1.0, 0.0, 0.0, 0.0), DriveInput.of(0.0, 0.0), False, 0.0)
    newest = clock.now().nanoseconds
    controller.posture.publish(msgs.leader_posture(ROBOT, newest, _leader(1.5),
                                                   DriveInput.of(1.0, 0.05), 0.0))
    # The same stamp again, then an older one that a link held back: neither is taken.
    for stamp in (newest, newest - 20_000_000):
        controller.posture.publish(msgs.leader_posture(ROBOT, stamp, _leader(9.0),
                                                       DriveInput.of(1.0, 0.05), 0.0))

    def tracked() -> bool:  # a status answering a state, after both rejections
        now = clock.now().nanoseconds
        controller.odom.publish(msgs.odometry("f1", ROBOT, now, state))
        controller.joints.publish(msgs.joint_states(ROBOT, now, state))
        probe.spin_for(0.02)
        found = [values(s) for s in controller.statuses()]
        return bool(found) and found[-1].get("rejected.out_of_order") == "1" and math.isfinite(
            float(found[-1][ControllerKey.REFERENCE_X]))

    assert probe.spin_until(tracked, TIMEOUT)
    last = values(controller.statuses()[-1])
    assert (last["rejected.duplicate"], last[ControllerKey.REJECTED]) == ("1", "2")
    # It tracks the posture it took (x = 1.5), not the dropped ones' (x = 9.0).
    assert float(last[ControllerKey.REFERENCE_X]) < 5.0
