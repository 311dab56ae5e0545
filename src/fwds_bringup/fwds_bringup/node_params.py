"""The nodes of a ``fwds run`` and their ROS parameters, from a scenario (pure).

One node per car, one leader driver, one controller per follower, exactly as
docs/dds_stack.md ("Nodes", "Parameters") fixes them. Who publishes and subscribes what is
written down once here (:func:`graph`), and each publisher's ``subscribers`` count is derived
from it, the orchestrator's recorder included, so the start gate cannot be miscounted by hand.
:func:`params_document` gives a node's ROS params file (``<node>: {ros__parameters: ...}``),
usable by hand: ``python -m <module> --ros-args --params-file FILE -r __node:=<node>``.
"""

from __future__ import annotations

import dataclasses
import enum
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import yaml

from fwds_bringup.scenario import Scenario
from fwds_kinematics.contract import (
    CLOCK_TOPIC,
    DIAGNOSTICS_TOPIC,
    LEADER_POSTURE_TOPIC,
    MARKERS_TOPIC,
    READY_TOPIC,
    START_TOPIC,
    cmd_drive_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_kinematics.follower import FollowerSpec
from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Profile, Straight
from fwds_kinematics.state import RobotParams

CAR_MODULE = "fwds_sim.car_node"
LEADER_MODULE = "fwds_sim.leader_node"
CONTROLLER_MODULE = "fwds_controller.controller_node"

LEADER_NODE = "leader_driver"
"""The one leader driver's node name."""

MARKER_PERIOD = 0.1
"""Markers every 0.1 s of the run's time (10 Hz, as the batch bag has them)."""
COMMAND_TIMEOUT = 0.5
"""Realtime: a car whose latest command is older than this (s) stops, and says so."""
STALE_TIMEOUT = 0.5
"""Realtime: a follower without a leader posture for this long (s) slows to a stop; the
driver offers it as the posture's QoS deadline and rejects older leader states."""
STOP_TIME = 1.0
"""Realtime: a stopping follower brakes from its top speed to rest in this long (s)."""

ParamValue = bool | int | float | str | list[str] | list[float]


class RunMode(enum.Enum):
    """How the nodes keep time (docs/dds_stack.md, "Lockstep" and "Realtime")."""

    LOCKSTEP = "lockstep"
    REALTIME = "realtime"


class QosKind(enum.Enum):
    """The QoS classes of docs/dds_stack.md, "QoS"."""

    DATA = "data"
    """Reliable, volatile, keep last 100."""
    CLOCK = "clock"
    """Reliable, volatile, keep last 10."""
    GATE = "gate"
    """Reliable, transient local, keep last 100."""


@dataclass(frozen=True)
class Topic:
    """A topic of the run: its name, ROS type (``pkg/msg/Name``) and QoS class."""

    name: str
    msgtype: str
    qos: QosKind


@dataclass(frozen=True)
class NodeSpec:
    """One node process: its ROS node name, Python module, and parameters (flat, dotted
    names as the node declares them)."""

    name: str
    module: str
    parameters: Mapping[str, ParamValue]


@dataclass(frozen=True)
class Endpoints:
    """The topics one node publishes and subscribes (one subscription per topic)."""

    node: str
    publishes: tuple[str, ...]
    subscribes: tuple[str, ...]


RECORDER = "fwds_recorder"
"""The orchestrator's own node: records every topic, runs the start gate and the clock."""

_ODOMETRY = "nav_msgs/msg/Odometry"
_JOINT_STATE = "sensor_msgs/msg/JointState"


def car_node(robot: str) -> str:
    """The node name of ``robot``'s simulated car."""
    return f"car_{robot}"


def controller_node(robot: str) -> str:
    """The node name of follower ``robot``'s controller."""
    return f"controller_{robot}"


def robot_names(scenario: Scenario) -> tuple[str, ...]:
    """The leader first, then the followers in the scenario's order."""
    formation = scenario.formation
    return (formation.leader.name, *(f.name for f in formation.followers))


def topics(scenario: Scenario) -> tuple[Topic, ...]:
    """Every topic of a run of ``scenario``: the contract's, ``/clock`` and the start gate's."""
    per_robot = [Topic(make(robot), msgtype, QosKind.DATA)
                 for robot in robot_names(scenario)
                 for make, msgtype in ((odom_topic, _ODOMETRY),
                                       (joint_states_topic, _JOINT_STATE),
                                       (cmd_drive_topic, _JOINT_STATE))]
    return (*per_robot,
            Topic(LEADER_POSTURE_TOPIC, _JOINT_STATE, QosKind.DATA),
            Topic(DIAGNOSTICS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", QosKind.DATA),
            Topic(MARKERS_TOPIC, "visualization_msgs/msg/MarkerArray", QosKind.DATA),
            Topic(CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", QosKind.CLOCK),
            Topic(READY_TOPIC, "std_msgs/msg/String", QosKind.GATE),
            Topic(START_TOPIC, "std_msgs/msg/Header", QosKind.GATE))


def graph(scenario: Scenario, mode: RunMode) -> tuple[Endpoints, ...]:
    """Who publishes and subscribes what (docs/dds_stack.md, "Nodes"), the recorder last.

    Only the data topics and ``/clock`` (which the driver follows in lockstep): every node also
    publishes ``/fwds/ready`` and subscribes ``/fwds/start``, which are transient local and
    need no matching before use.
    """
    leader = scenario.formation.leader.name
    robots = robot_names(scenario)
    clock = (CLOCK_TOPIC,) if mode is RunMode.LOCKSTEP else ()
    cars = [Endpoints(car_node(r), (odom_topic(r), joint_states_topic(r), DIAGNOSTICS_TOPIC),
                      (cmd_drive_topic(r),)) for r in robots]
    driver = Endpoints(
        LEADER_NODE,
        (cmd_drive_topic(leader), LEADER_POSTURE_TOPIC, MARKERS_TOPIC, DIAGNOSTICS_TOPIC),
        (odom_topic(leader), joint_states_topic(leader), DIAGNOSTICS_TOPIC, *clock))
    controllers = [Endpoints(controller_node(f.name), (cmd_drive_topic(f.name), DIAGNOSTICS_TOPIC),
                             (LEADER_POSTURE_TOPIC, odom_topic(f.name),
                              joint_states_topic(f.name)))
                   for f in scenario.formation.followers]
    recorded = tuple(t.name for t in topics(scenario) if t.qos is not QosKind.GATE)
    recorder = Endpoints(RECORDER, clock, recorded)
    return (*cars, driver, *controllers, recorder)


def publisher_counts(scenario: Scenario, mode: RunMode) -> dict[str, int]:
    """For each topic of :func:`graph`, how many publishers it has: what each of its
    subscriptions must have matched before the run starts."""
    return dict(Counter(topic for e in graph(scenario, mode) for topic in e.publishes))


def subscription_counts(scenario: Scenario, mode: RunMode) -> dict[str, int]:
    """For each topic of :func:`graph`, how many subscriptions it has (one per node, the
    recorder's included): what each of its publishers must have matched before the start."""
    return dict(Counter(topic for e in graph(scenario, mode) for topic in e.subscribes))


def _counts(topics: tuple[str, ...], counts: Mapping[str, int]) -> list[str]:
    return [f"{topic}={counts.get(topic, 0)}" for topic in topics]


def _robot(robot: RobotParams) -> dict[str, ParamValue]:
    limits = robot.limits
    return {
        "model": robot.model.value,
        "wheelbase": float(robot.wheelbase),
        "wheel_radius": float(robot.wheel_radius),
        "limits.max_speed": float(limits.max_speed),
        "limits.max_steer_rate": float(limits.max_steer_rate),
        "limits.max_steer": float(limits.max_steer),
        "limits.jam_angle": float(limits.jam_angle),
    }


def _profile(profile: Profile) -> dict[str, ParamValue]:
    """The profile as parallel arrays, one entry a segment; unused entries 0.0 or ""."""
    columns: dict[str, list[float]] = {key: [] for key in (
        "duration", "nu", "omega", "speed", "radius", "period")}
    kinds: list[str] = []
    turns: list[str] = []
    for segment in profile.segments:
        row = dict.fromkeys(columns, 0.0)
        row["duration"] = float(segment.duration)
        turn = ""
        if isinstance(segment, ConstantInputs):
            kind, row["nu"], row["omega"] = "constant", segment.nu, segment.omega
        elif isinstance(segment, Circle):
            kind, row["speed"], row["radius"] = "circle", segment.speed, segment.radius
            turn = segment.turn.value
        elif isinstance(segment, Straight):
            kind, row["speed"] = "straight", segment.speed
        else:
            assert isinstance(segment, FigureEight)
            kind, row["speed"], row["period"] = "figure_eight", segment.speed, segment.period
        kinds.append(kind)
        turns.append(turn)
        for key, value in row.items():
            columns[key].append(float(value))
    params: dict[str, ParamValue] = {"profile.kind": kinds}
    params.update({f"profile.{key}": values for key, values in columns.items()})
    params["profile.turn"] = turns
    return params


def _controller(spec: FollowerSpec) -> dict[str, ParamValue]:
    controller = spec.controller
    params: dict[str, ParamValue] = {"controller": controller.name.value,
                                     "reference": controller.reference.value}
    params.update({f"gains.{field.name}": float(getattr(controller.gains, field.name))
                   for field in dataclasses.fields(controller.gains)})
    return params


def node_specs(scenario: Scenario, mode: RunMode) -> tuple[NodeSpec, ...]:
    """Every node of a run of ``scenario`` in ``mode``: the cars (leader first), the leader
    driver, then one controller per follower."""
    formation, timing, rates = scenario.formation, scenario.timing, scenario.rates
    leader = formation.leader
    endpoints = {e.node: e for e in graph(scenario, mode)}
    subscriptions = subscription_counts(scenario, mode)
    publishers = publisher_counts(scenario, mode)

    def common(robot: str, node: str, rate_hz: float) -> dict[str, ParamValue]:
        return {"robot": robot, "mode": mode.value, "dt": float(timing.dt),
                "rate_hz": float(rate_hz),
                "subscribers": _counts(endpoints[node].publishes, subscriptions),
                "publishers": _counts(endpoints[node].subscribes, publishers)}

    initial = {leader.name: scenario.initial.leader} | {
        f.name: p for f, p in zip(formation.followers, scenario.initial.followers, strict=True)}
    robots = {leader.name: leader.robot} | {f.name: f.robot for f in formation.followers}
    cars = [NodeSpec(car_node(name), CAR_MODULE, {
        **common(name, car_node(name), rates.car_hz),
        **_robot(robots[name]),
        "initial.x": float(initial[name].x),
        "initial.y": float(initial[name].y),
        "initial.theta": float(initial[name].theta),
        "initial.phi": float(initial[name].phi),
        "steps": timing.steps,
        "command_timeout": COMMAND_TIMEOUT,
    }) for name in robot_names(scenario)]
    # The driver answers each leader state, so it runs at the car's rate. In lockstep it
    # answers step k only once the recorder's /clock has reached t_k: that holds every car,
    # and the run, to the recorder's pace (docs/dds_stack.md, "Lockstep").
    driver = NodeSpec(LEADER_NODE, LEADER_MODULE, {
        **common(leader.name, LEADER_NODE, rates.car_hz),
        **_robot(leader.robot),
        **_profile(leader.profile),
        "robots": list(robot_names(scenario)),
        "wheelbases": [float(robots[name].wheelbase) for name in robot_names(scenario)],
        "marker_period": MARKER_PERIOD,
        "stale_timeout": STALE_TIMEOUT,
    })
    # Realtime controllers run on their own timers: their step is their period.
    control_dt = (timing.dt * timing.control_every if mode is RunMode.LOCKSTEP
                  else 1.0 / rates.controller_hz)
    controllers = [NodeSpec(controller_node(f.name), CONTROLLER_MODULE, {
        **common(f.name, controller_node(f.name), rates.controller_hz),
        **_robot(f.robot),
        "leader": leader.name,
        "leader_wheelbase": float(leader.robot.wheelbase),
        "slot.distance": float(f.slot.distance),
        "slot.bearing": float(f.slot.bearing),
        **_controller(f),
        "control_dt": float(control_dt),
        "divergence_distance": float(timing.divergence_distance),
        "stale_timeout": STALE_TIMEOUT,
        "max_decel": float(f.robot.limits.max_speed) / STOP_TIME,
    }) for f in formation.followers]
    return (*cars, driver, *controllers)


def params_document(spec: NodeSpec) -> str:
    """``spec``'s ROS params file: ``<node>: {ros__parameters: {...}}``, dotted names nested."""
    nested: dict[str, object] = {}
    for name, value in spec.parameters.items():
        *parents, leaf = name.split(".")
        level = nested
        for parent in parents:
            child = level.setdefault(parent, {})
            assert isinstance(child, dict)
            level = child
        level[leaf] = value
    return yaml.safe_dump({spec.name: {"ros__parameters": nested}}, sort_keys=False,
                          default_flow_style=None, width=100)


def write_params(spec: NodeSpec, folder: Path) -> Path:
    """Write ``spec``'s params file as ``folder/<node>.yaml`` and return its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{spec.name}.yaml"
    path.write_text(params_document(spec), encoding="utf-8")
    return path
