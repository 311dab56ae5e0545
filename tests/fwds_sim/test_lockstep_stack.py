"""A whole formation in lockstep over DDS equals the batch simulator to 1e-9 m
(docs/architecture.md, "What the two engines promise").

Every node class runs in this one process (they take their parameters as overrides, and
several share a process and an executor); the probe is the start gate's and the clock's
authority, as the recorder is in a run. Leader and
two followers (an FWDS car and a conventional one, on two laws, the law every second step).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from fwds_bringup.dds.lockstep import Lockstep
from fwds_controller.controller_node import FollowerControllerNode
from fwds_kinematics.batch import Formation, InitialState, LeaderSpec, SimResult, Timing, simulate
from fwds_kinematics.controllers import CascadeGains, ControllerName, FrontPointGains
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.formation import Slot
from fwds_kinematics.leader import Circle, Profile
from fwds_kinematics.reference import ReferenceKind
from fwds_kinematics.state import Limits, ModelKind, Posture, RobotParams
from fwds_sim.car_node import CarNode
from fwds_sim.leader_node import LeaderDriverNode
from fwds_sim.ros import messages as msgs
from fwds_sim.ros.qos import CLOCK_QOS, DATA_QOS
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)
from tests.support.ros_support import Probe, RosDomain, controller_state

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]  # each test: a few seconds
DT, STEPS, CONTROL_EVERY = 0.01, 300, 2
LIMITS = Limits(3.0, 3.0, math.radians(89.0), math.radians(85.0))
FWDS = RobotParams(ModelKind.FWDS, 0.5, 0.05, LIMITS)
CONVENTIONAL = RobotParams(ModelKind.CONVENTIONAL, 0.45, 0.07, LIMITS)
FORMATION = Formation(
    LeaderSpec("lead", FWDS, Profile((Circle(1.0, 5.0),))),
    (FollowerSpec("f1", FWDS, Slot(1.9, math.radians(-45.0)), ControllerSpec(
        ControllerName.FRONT_POINT, FrontPointGains(), ReferenceKind.FEASIBLE)),
     FollowerSpec("f2", CONVENTIONAL, Slot(1.9, math.radians(45.0)), ControllerSpec(
         ControllerName.CASCADE, CascadeGains(), ReferenceKind.FEASIBLE))))
INITIAL = InitialState(Posture.of(2.0, 1.0, math.radians(30.0), 0.1), (
    Posture.of(1.5, 1.5, math.radians(-15.0), math.radians(45.0)),
    Posture.of(1.5, 0.5, math.radians(-15.0), math.radians(-45.0))))
ROBOTS = ("lead", "f1", "f2")


def _robot(robot: RobotParams) -> dict[str, object]:
    limits = robot.limits
    return {"model": robot.model.value, "wheelbase": robot.wheelbase,
            "wheel_radius": robot.wheel_radius, "limits.max_speed": limits.max_speed,
            "limits.max_steer_rate": limits.max_steer_rate, "limits.max_steer": limits.max_steer,
            "limits.jam_angle": limits.jam_angle}


def _overrides(parameters: dict[str, object]) -> list[Parameter]:
    return [Parameter(name, value=value)  # type: ignore[no-untyped-call]
            for name, value in parameters.items()]


def _nodes(domain: RosDomain) -> list[Node]:
    """The run's nodes; ``subscribers`` counts the probe, which subscribes to everything."""
    lead, followers = FORMATION.leader, FORMATION.followers
    common = {"mode": "lockstep", "dt": DT, "rate_hz": 100.0}
    nodes: list[Node] = []
    cars: list[tuple[LeaderSpec | FollowerSpec, Posture]] = [
        (lead, INITIAL.leader), *zip(followers, INITIAL.followers, strict=True)]
    for spec, posture in cars:
        readers = 2  # the probe, and the driver (the leader's) or the own controller
        nodes.append(CarNode(f"car_{spec.name}", context=domain.context, parameter_overrides=(
            _overrides({**common, "robot": spec.name, **_robot(spec.robot), "steps": STEPS,
                        "initial.x": float(posture.x), "initial.y": float(posture.y),
                        "initial.theta": float(posture.theta),
                        "initial.phi": float(posture.phi),
                        "subscribers": [f"{odom_topic(spec.name)}={readers}",
                                        f"{joint_states_topic(spec.name)}={readers}",
                                        f"{DIAGNOSTICS_TOPIC}=1"],
                        "publishers": [f"{cmd_drive_topic(spec.name)}=1"]}))))
    segment = lead.profile.segments[0]
    assert isinstance(segment, Circle)
    nodes.append(LeaderDriverNode(context=domain.context, parameter_overrides=_overrides({
        **common, "robot": lead.name, **_robot(lead.robot),
        "profile.kind": ["circle"], "profile.duration": [math.inf], "profile.nu": [0.0],
        "profile.omega": [0.0], "profile.speed": [segment.speed],
        "profile.radius": [segment.radius], "profile.turn": [segment.turn.value],
        "profile.period": [0.0], "robots": list(ROBOTS),
        "wheelbases": [FWDS.wheelbase, FWDS.wheelbase, CONVENTIONAL.wheelbase],
        "subscribers": [f"{cmd_drive_topic(lead.name)}=2", f"{LEADER_POSTURE_TOPIC}=3",
                        f"{MARKERS_TOPIC}=1", f"{DIAGNOSTICS_TOPIC}=1"],
        "publishers": [f"{odom_topic(lead.name)}=1", f"{joint_states_topic(lead.name)}=1",
                       *(f"{controller_state_topic(f.name)}=1" for f in followers),
                       f"{CLOCK_TOPIC}=1"]})))
    for spec in followers:
        gains = {f"gains.{f.name}": float(getattr(spec.controller.gains, f.name))
                 for f in dataclasses.fields(spec.controller.gains)}
        nodes.append(FollowerControllerNode(
            f"controller_{spec.name}", context=domain.context, parameter_overrides=_overrides({
                **common, "robot": spec.name, **_robot(spec.robot), "leader": lead.name,
                "followable": [lead.name], "followable_wheelbases": [lead.robot.wheelbase],
                "slot.distance": float(spec.slot.distance),
                "slot.bearing": float(spec.slot.bearing),
                "controller": spec.controller.name.value,
                "reference": spec.controller.reference.value, **gains,
                "control_dt": DT * CONTROL_EVERY, "divergence_distance": 50.0,
                "subscribers": [f"{cmd_drive_topic(spec.name)}=2",
                                f"{controller_state_topic(spec.name)}=2",
                                f"{DIAGNOSTICS_TOPIC}=1"],
                "publishers": [f"{LEADER_POSTURE_TOPIC}=1", f"{odom_topic(spec.name)}=1",
                               f"{joint_states_topic(spec.name)}=1"]})))
    return nodes


def _batch() -> SimResult:
    return simulate(FORMATION, INITIAL, Timing(DT, STEPS * DT, CONTROL_EVERY))


def test_a_lockstep_run_over_dds_equals_the_batch_run(probe: Probe, ros_domain: RosDomain
                                                      ) -> None:
    clock = probe.publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
    authority = Lockstep(ROBOTS, DT, STEPS)
    odom: dict[str, list[Any]] = {r: [] for r in ROBOTS}

    def tick(robot: str) -> Callable[[Odometry], None]:
        def take(msg: Odometry) -> None:
            odom[robot].append(msg)
            for k in authority.odometry(robot, msgs.from_time(msg.header.stamp)):
                clock.publish(msgs.clock(msgs.nanoseconds(k * DT)))

        return take

    for robot in ROBOTS:
        probe.node.create_subscription(Odometry, odom_topic(robot), tick(robot), DATA_QOS)
    joints = {r: probe.collect(JointState, joint_states_topic(r)) for r in ROBOTS}
    commands = {r: probe.collect(JointState, cmd_drive_topic(r)) for r in ROBOTS}
    probe.collect(JointState, LEADER_POSTURE_TOPIC)
    markers: list[Any] = probe.collect(MarkerArray, MARKERS_TOPIC)
    probe.collect(DiagnosticArray, DIAGNOSTICS_TOPIC)
    controller_states = {f: probe.collect(JointState, controller_state_topic(f))
                         for f in ROBOTS[1:]}
    nodes = _nodes(ros_domain)
    for node in nodes:
        probe.add(node)
    probe.wait_for_subscribers(clock, 1)
    probe.start(*(node.get_name() for node in nodes))
    assert probe.spin_until(lambda: all(len(c) == STEPS + 1 for c in commands.values()), 60.0), (
        {r: len(c) for r, c in commands.items()})
    probe.spin_for(0.2)  # the last statuses

    batch = _batch()
    traces = {"lead": batch.leader, **{f.car.name: f.car for f in batch.followers}}
    for robot in ROBOTS:
        trace = traces[robot]
        model = (FWDS if robot != "f2" else CONVENTIONAL)
        states = [msgs.car_posture(msgs.parse_odometry(o, robot),
                                   msgs.parse_joint_states(j, model.model))
                  for o, j in zip(odom[robot], joints[robot], strict=True)]
        assert [msgs.from_time(o.header.stamp) for o in odom[robot]] == [
            msgs.nanoseconds(k * DT) for k in range(STEPS + 1)]
        for name in ("x", "y", "phi"):
            got = np.array([float(getattr(s, name)) for s in states])
            np.testing.assert_allclose(got, getattr(trace.posture, name), rtol=0, atol=1e-9)
        theta = np.array([float(s.theta) for s in states])
        assert np.max(np.abs(np.remainder(theta - trace.posture.theta + np.pi, 2 * np.pi)
                             - np.pi)) < 1e-9
        sent = [msgs.parse_cmd_drive(c, model) for c in commands[robot]]
        np.testing.assert_allclose([float(c.command.nu) for c in sent], trace.command.nu,
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose([float(c.command.omega) for c in sent], trace.command.omega,
                                   rtol=0, atol=1e-9)
    for follower in batch.followers:
        reported = [controller_state(m)
                    for m in controller_states[follower.car.name]]
        assert len(reported) == STEPS + 1
        np.testing.assert_allclose([s.position_error for s in reported],
                                   follower.position_error, rtol=0, atol=1e-9)
        np.testing.assert_allclose([float(s.state.x) for s in reported],
                                   follower.car.posture.x, rtol=0, atol=1e-9)
        np.testing.assert_allclose([float(s.state.phi) for s in reported],
                                   follower.car.posture.phi, rtol=0, atol=1e-9)
        assert [s.saturated for s in reported] == follower.car.saturated.tolist()
        assert [s.frame_switches for s in reported] == (
            follower.frame_switches.astype(int).tolist())
    assert len(markers) == STEPS // 10 + 1  # every 0.1 s of sim time, steps 0, 10, ..., 300
    for node in nodes:
        node.destroy_node()  # type: ignore[no-untyped-call]
