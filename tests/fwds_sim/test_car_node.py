"""The car node over DDS, in a process of its own: parameters, lockstep steps, bad commands,
the realtime command timeout."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from fwds_kinematics.integrate import advance
from fwds_kinematics.state import DriveInput, Limits, ModelKind, Posture, RobotParams
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.spin import EXIT_BAD_PARAMETER
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    CarKey,
    car_status_name,
    cmd_drive_topic,
    joint_states_topic,
    odom_topic,
)
from tests.support.ros_support import NodeProcess, Probe, RosDomain, statuses, values

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]  # each test: a few seconds
MODULE = "fwds_sim.car_node"
ROBOT = RobotParams(ModelKind.CONVENTIONAL, 0.4, 0.08, Limits(2.0, 1.5, 1.2, 1.1))
INITIAL = Posture.of(1.0, -0.5, 0.3, 0.2)
DT = 0.01
TIMEOUT = 10.0


def _parameters(**changes: object) -> dict[str, object]:
    limits = ROBOT.limits
    return {"robot": "c1", "mode": "lockstep", "dt": DT, "rate_hz": 50.0, "steps": 3,
            "subscribers": [f"{odom_topic('c1')}=1", f"{joint_states_topic('c1')}=1",
                            f"{DIAGNOSTICS_TOPIC}=1"],
            "publishers": [f"{cmd_drive_topic('c1')}=1"],
            "model": ROBOT.model.value, "wheelbase": ROBOT.wheelbase,
            "wheel_radius": ROBOT.wheel_radius, "limits.max_speed": limits.max_speed,
            "limits.max_steer_rate": limits.max_steer_rate, "limits.max_steer": limits.max_steer,
            "limits.jam_angle": limits.jam_angle, "initial.x": float(INITIAL.x),
            "initial.y": float(INITIAL.y), "initial.theta": float(INITIAL.theta),
            "initial.phi": float(INITIAL.phi), "command_timeout": 0.3, **changes}


class _Car:
    """A car process and the probe's view of it."""

    def __init__(self, probe: Probe, domain: RosDomain, folder: Path, **changes: object) -> None:
        self.process = NodeProcess(MODULE, "car_c1", _parameters(**changes), domain, folder)
        self.probe = probe
        self.odom: list[Any] = probe.collect(Odometry, odom_topic("c1"))
        self.joints: list[Any] = probe.collect(JointState, joint_states_topic("c1"))
        self.diagnostics: list[Any] = probe.collect(DiagnosticArray, DIAGNOSTICS_TOPIC)
        self.commands = probe.publisher(JointState, cmd_drive_topic("c1"))

    def start(self) -> None:
        self.probe.start("car_c1")
        self.probe.wait_for_subscribers(self.commands, 1)
        self.wait_for_states(1)

    def wait_for_states(self, count: int, timeout: float = TIMEOUT) -> None:
        assert self.probe.spin_until(
            lambda: len(self.odom) >= count and len(self.joints) >= count, timeout), (
            f"{len(self.odom)} states of {count}\n{self.process.output()}")

    def command(self, stamp_ns: int, nu: float, omega: float) -> Any:
        msg = msgs.cmd_drive(ROBOT, stamp_ns, DriveInput.of(nu, omega))
        self.commands.publish(msg)
        return msg

    def posture(self, k: int) -> tuple[msgs.OdomReading, msgs.JointReading]:
        return (msgs.parse_odometry(self.odom[k], "c1"),
                msgs.parse_joint_states(self.joints[k], ROBOT.model))

    def car_statuses(self) -> list[dict[str, str]]:
        return [values(s) for s in statuses(self.diagnostics, car_status_name("c1"))]


@pytest.mark.parametrize(("changes", "named"), [
    ({"limits.max_steer": 2.0}, "limits.max_steer"),
    ({"steps": 0}, "steps"),
    ({"mode": "fast"}, "mode"),
    ({"subscribers": ["/c1/cmd_drive=1"]}, "subscribers"),
    ({"initial.phi": 1.3}, "initial.phi"),
    ({"wheelbse": 0.4}, "wheelbse"),
    ({"engine": "jax"}, "engine"),
])
def test_an_invalid_parameter_exits_2_naming_it(
        changes: dict[str, object], named: str, ros_domain: RosDomain, tmp_path: Path) -> None:
    car = NodeProcess(MODULE, "car_c1", _parameters(**changes), ros_domain, tmp_path)
    assert car.wait(TIMEOUT) == EXIT_BAD_PARAMETER
    assert f": {named}: expected " in car.output()


def test_a_lockstep_car_advances_exactly_on_a_matching_stamp(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    car = _Car(probe, ros_domain, tmp_path)
    car.start()
    odom, joints = car.posture(0)
    assert (odom.stamp_ns, odom.x, odom.y, joints.phi) == (0, 1.0, -0.5, 0.2)
    assert (odom.vx, joints.omega, joints.wheel_angle) == (0.0, 0.0, 0.0)  # no command yet
    posture, wheel_angle = INITIAL, 0.0
    for k, (nu, omega) in enumerate([(1.0, 0.5), (3.0, -2.0), (0.5, 0.0)]):
        sent = car.command(msgs.nanoseconds(k * DT), nu, omega)
        car.wait_for_states(k + 2)
        # The car integrates what it decodes: nu = (nu / r) * r.
        expected = advance(ROBOT, posture, msgs.parse_cmd_drive(sent, ROBOT).command, DT)
        odom, joints = car.posture(k + 1)
        assert odom.stamp_ns == msgs.nanoseconds((k + 1) * DT)
        assert (odom.x, odom.y, joints.phi) == (float(expected.posture.x),
                                                float(expected.posture.y),
                                                float(expected.posture.phi))
        assert abs(math.remainder(odom.theta - float(expected.posture.theta), math.tau)) < 1e-15
        # The state reports the command it held over the step, after the limits.
        applied = expected.applied
        assert (joints.omega, joints.wheel_rate) == (float(applied.omega),
                                                     float(applied.nu) / ROBOT.wheel_radius)
        wheel_angle += float(applied.nu) / ROBOT.wheel_radius * DT
        assert joints.wheel_angle == pytest.approx(wheel_angle, abs=1e-12)
        posture = expected.posture
    assert float(expected.applied.omega) != -2.0  # the second command was cut by the limits
    car.command(msgs.nanoseconds(3 * DT), 1.0, 0.0)  # answers the last state: no state 4
    probe.spin_for(0.3)
    assert len(car.odom) == 4
    assert "spinning with the EventsExecutor" in car.process.output()
    assert car.process.stop() == 0


def test_a_wrong_stamp_or_a_nan_is_rejected_counted_and_the_car_runs_on(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    car = _Car(probe, ros_domain, tmp_path)
    car.start()
    car.command(msgs.nanoseconds(5 * DT), 1.0, 0.0)  # not the current step's stamp
    car.command(0, math.nan, 0.0)
    nan_steer = msgs.cmd_drive(ROBOT, 0, DriveInput.of(1.0, 0.0))
    nan_steer.velocity = [1.0, math.inf]
    car.commands.publish(nan_steer)

    def counted() -> bool:
        return any(s[CarKey.REJECTED] == "3" for s in car.car_statuses())

    assert probe.spin_until(counted, TIMEOUT), car.car_statuses()
    last = car.car_statuses()[-1]
    assert (last["rejected.wrong_stamp"], last["rejected.not_finite"]) == ("1", "2")
    assert len(car.odom) == 1  # none of them moved the car
    car.command(0, 1.0, 0.0)
    car.wait_for_states(2)
    assert msgs.parse_odometry(car.odom[1], "c1").x > 1.0
    assert car.process.stop() == 0


def test_a_realtime_car_stops_when_its_command_is_older_than_the_timeout(
        probe: Probe, ros_domain: RosDomain, tmp_path: Path) -> None:
    car = _Car(probe, ros_domain, tmp_path, mode="realtime", rate_hz=50.0)
    car.start()
    clock = probe.node.get_clock()
    for _ in range(15):  # 0.3 s of commands at 50 Hz
        last_ns = clock.now().nanoseconds
        car.command(last_ns, 1.0, 0.0)
        probe.spin_for(0.02)
    moving = msgs.parse_odometry(car.odom[-1], "c1")
    assert moving.vx > 0.5
    assert car.car_statuses()[-1]["jammed"] == "false"

    def stopped() -> bool:
        timed_out = [s for s in statuses(car.diagnostics, car_status_name("c1"))
                     if s.message == "command timeout: stopped"]
        return bool(timed_out) and msgs.parse_odometry(car.odom[-1], "c1").vx == 0.0

    assert probe.spin_until(stopped, 2.0), [s.message for s in car.diagnostics[-1].status]
    # Within the timeout and a few periods of the last command (the probe's spin slices).
    assert (clock.now().nanoseconds - last_ns) / 1e9 < 0.3 + 0.15
    probe.spin_for(0.2)
    still = [msgs.parse_odometry(m, "c1").x for m in car.odom[-5:]]
    assert np.ptp(still) == 0.0
    assert car.process.stop() == 0
