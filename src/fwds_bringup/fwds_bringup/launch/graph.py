"""The node graph of a ``fwds run``, from a scenario (pure): the topics of the run, the nodes
(one per car, one leader driver, one link node per impaired posture or command link, one
controller per follower, as docs/dds_stack.md "Nodes" fixes them) and who publishes and
subscribes what.

Written down once here (:func:`graph`), the publisher and subscription counts of every topic
are derived from it, the orchestrator's recorder included, so the start gate cannot be
miscounted by hand.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

from fwds_bringup.scenario.scenario import Scenario
from fwds_kinematics.follower import FollowerSpec
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    CLOCK_TYPE,
    DIAGNOSTIC_ARRAY_TYPE,
    DIAGNOSTICS_TOPIC,
    HEADER_TYPE,
    JOINT_STATE_TYPE,
    LEADER_POSTURE_TOPIC,
    MARKER_ARRAY_TYPE,
    MARKERS_TOPIC,
    ODOMETRY_TYPE,
    PARAMETER_EVENT_TYPE,
    PARAMETER_EVENTS_TOPIC,
    READY_TOPIC,
    START_TOPIC,
    STRING_TYPE,
    Carried,
    LinkTopics,
    RunMode,
    broadcast_topic,
    cmd_drive_topic,
    controller_state_topic,
    followed_topic,
    joint_states_topic,
    link_topics,
    odom_topic,
)
from fwds_sim.wire.qos import QosKind

CAR_MODULE = "fwds_sim.car_node"
LEADER_MODULE = "fwds_sim.leader_node"
CONTROLLER_MODULE = "fwds_controller.controller_node"
LINK_MODULE = "fwds_sim.link_node"


LEADER_NODE = "leader_driver"
"""The one leader driver's node name."""


ParamValue = bool | int | float | str | list[str] | list[float] | list[int]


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


def car_node(robot: str) -> str:
    """The node name of ``robot``'s simulated car."""
    return f"car_{robot}"


def controller_node(robot: str) -> str:
    """The node name of follower ``robot``'s controller."""
    return f"controller_{robot}"


def link_node(robot: str) -> str:
    """The node name of follower ``robot``'s posture link."""
    return f"link_{robot}"


def command_link_node(robot: str) -> str:
    """The node name of follower ``robot``'s command link."""
    return f"command_link_{robot}"


def linked(scenario: Scenario) -> tuple[str, ...]:
    """The followers whose posture link is impaired: each has a link node."""
    return tuple(scenario.links.impaired_postures)


def command_linked(scenario: Scenario) -> tuple[str, ...]:
    """The followers whose command link is impaired: each has a command link node."""
    return tuple(scenario.links.impaired_commands)


def followed_robots(scenario: Scenario, follower: FollowerSpec) -> tuple[str, ...]:
    """Every robot ``follower`` follows during a run of ``scenario``: at the start, then
    after each follows event, without repeats."""
    formation = scenario.formation
    index = [f.name for f in formation.followers].index(follower.name)
    changes = formation.refollows[index] if formation.refollows else ()
    return tuple(dict.fromkeys([follower.follows or formation.leader.name,
                                *(change.follows for change in changes)]))


def followed_topics(scenario: Scenario, follower: FollowerSpec) -> tuple[str, ...]:
    """The broadcasts ``follower`` reads (:func:`followed_robots`' topics)."""
    leader = scenario.formation.leader.name
    return tuple(followed_topic(r, leader) for r in followed_robots(scenario, follower))


def neighbour_topics(scenario: Scenario, follower: FollowerSpec) -> tuple[str, ...]:
    """The broadcasts ``follower``'s safety filter reads (every other robot's; none without
    the filter)."""
    formation = scenario.formation
    if formation.safety_filter is None:
        return ()
    return (LEADER_POSTURE_TOPIC, *(broadcast_topic(f.name) for f in formation.followers
                                    if f.name != follower.name))


def broadcasters(scenario: Scenario) -> tuple[str, ...]:
    """The followers some follower follows during the run: each broadcasts its posture."""
    return scenario.formation.broadcasters()


def posture_link(scenario: Scenario, follower: FollowerSpec) -> LinkTopics:
    """``follower``'s posture link's topics, from the broadcast it reads (a linked follower
    follows one robot for the whole run: the scenario refuses a follows event for it)."""
    return link_topics(follower.name, Carried.POSTURE, followed_topics(scenario, follower)[0])


def robot_names(scenario: Scenario) -> tuple[str, ...]:
    """The leader first, then the followers in the scenario's order."""
    formation = scenario.formation
    return (formation.leader.name, *(f.name for f in formation.followers))


def topics(scenario: Scenario) -> tuple[Topic, ...]:
    """Every topic of a run of ``scenario``: the contract's (with both sides of each impaired
    link), ``/clock``, ``/parameter_events`` and the start gate's."""
    per_robot = [Topic(make(robot), msgtype, QosKind.DATA)
                 for robot in robot_names(scenario)
                 for make, msgtype in ((odom_topic, ODOMETRY_TYPE),
                                       (joint_states_topic, JOINT_STATE_TYPE),
                                       (cmd_drive_topic, JOINT_STATE_TYPE))]
    states = [Topic(controller_state_topic(f.name), JOINT_STATE_TYPE, QosKind.DATA)
              for f in scenario.formation.followers]
    links = [Topic(name, msgtype, QosKind.DATA) for link in _links(scenario)
             for name, msgtype in ((link.delivered, JOINT_STATE_TYPE),
                                   (link.status, DIAGNOSTIC_ARRAY_TYPE))]
    broadcasts = [Topic(broadcast_topic(name), JOINT_STATE_TYPE, QosKind.DATA)
                  for name in broadcasters(scenario)]
    return (*per_robot, *states, *links,
            Topic(LEADER_POSTURE_TOPIC, JOINT_STATE_TYPE, QosKind.DATA), *broadcasts,
            Topic(DIAGNOSTICS_TOPIC, DIAGNOSTIC_ARRAY_TYPE, QosKind.DATA),
            Topic(MARKERS_TOPIC, MARKER_ARRAY_TYPE, QosKind.DATA),
            Topic(CLOCK_TOPIC, CLOCK_TYPE, QosKind.CLOCK),
            Topic(PARAMETER_EVENTS_TOPIC, PARAMETER_EVENT_TYPE, QosKind.DATA),
            Topic(READY_TOPIC, STRING_TYPE, QosKind.GATE),
            Topic(START_TOPIC, HEADER_TYPE, QosKind.GATE))


def graph(scenario: Scenario, mode: RunMode) -> tuple[Endpoints, ...]:
    """Who publishes and subscribes what (docs/dds_stack.md, "Nodes"), the recorder last.

    Only the data topics and ``/clock`` (which the driver follows in lockstep): every node also
    publishes ``/fwds/ready`` and subscribes ``/fwds/start``, which are transient local and
    need no matching before use.
    """
    leader = scenario.formation.leader.name
    robots = robot_names(scenario)
    clock = (CLOCK_TOPIC,) if mode is RunMode.LOCKSTEP else ()
    commanded = command_linked(scenario)
    cars = [Endpoints(car_node(r), (odom_topic(r), joint_states_topic(r), DIAGNOSTICS_TOPIC),
                      link_topics(r, Carried.COMMAND).inputs(r in commanded, mode))
            for r in robots]
    driver = Endpoints(
        LEADER_NODE,
        (cmd_drive_topic(leader), LEADER_POSTURE_TOPIC, MARKERS_TOPIC, DIAGNOSTICS_TOPIC),
        (odom_topic(leader), joint_states_topic(leader),
         *(controller_state_topic(f.name) for f in scenario.formation.followers), *clock))
    impaired = linked(scenario)
    links = [Endpoints(node, (link.delivered, link.status), (link.sent,))
             for node, link in zip((*map(link_node, impaired),
                                    *map(command_link_node, commanded)),
                                   _links(scenario), strict=True)]
    broadcasting = broadcasters(scenario)
    controllers = [Endpoints(controller_node(f.name), (
        cmd_drive_topic(f.name), controller_state_topic(f.name), DIAGNOSTICS_TOPIC,
        *((broadcast_topic(f.name),) if f.name in broadcasting else ())),
        tuple(dict.fromkeys([
            *(posture_link(scenario, f).inputs(True, mode) if f.name in impaired
              else followed_topics(scenario, f)), *neighbour_topics(scenario, f),
            odom_topic(f.name), joint_states_topic(f.name)])))
                   for f in scenario.formation.followers]
    recorded = tuple(t.name for t in topics(scenario) if t.qos is not QosKind.GATE)
    recorder = Endpoints(RECORDER, clock, recorded)
    return (*cars, driver, *links, *controllers, recorder)


def guarded_topics(scenario: Scenario) -> frozenset[str]:
    """The topics whose subscribers take only the graph's publishers (docs/security.md): the
    leader posture and each posture link's copies of it, each car's commands and each command
    link's copies of them, and ``/clock``."""
    return frozenset({LEADER_POSTURE_TOPIC, CLOCK_TOPIC,
                      *map(broadcast_topic, broadcasters(scenario)),
                      *map(cmd_drive_topic, robot_names(scenario)),
                      *(link.delivered for link in _links(scenario))})


def publisher_nodes(scenario: Scenario, mode: RunMode) -> dict[str, tuple[str, ...]]:
    """For each topic of :func:`graph` and of the start gate, the nodes (fully qualified) that
    publish it: every node its name on ``/fwds/ready``, the recorder ``/fwds/start``."""
    nodes: dict[str, list[str]] = {}
    for endpoints in graph(scenario, mode):
        gate = (START_TOPIC,) if endpoints.node == RECORDER else (READY_TOPIC,)
        for topic in (*endpoints.publishes, *gate):
            nodes.setdefault(topic, []).append(f"/{endpoints.node}")
    return {topic: tuple(names) for topic, names in nodes.items()}


def sources(scenario: Scenario, mode: RunMode) -> dict[str, tuple[str, ...]]:
    """For each guarded topic of a run (:func:`guarded_topics`), the nodes that publish it:
    the only publishers its subscribers trust."""
    guarded = guarded_topics(scenario)
    return {topic: nodes for topic, nodes in publisher_nodes(scenario, mode).items()
            if topic in guarded}


def _links(scenario: Scenario) -> list[LinkTopics]:
    """The impaired links' topics: the posture links, then the command links."""
    followers = {f.name: f for f in scenario.formation.followers}
    return ([posture_link(scenario, followers[f]) for f in linked(scenario)]
            + [link_topics(f, Carried.COMMAND) for f in command_linked(scenario)])


def publisher_counts(scenario: Scenario, mode: RunMode) -> dict[str, int]:
    """For each topic of :func:`graph`, how many publishers it has: what each of its
    subscriptions must have matched before the run starts."""
    return dict(Counter(topic for e in graph(scenario, mode) for topic in e.publishes))


def subscription_counts(scenario: Scenario, mode: RunMode) -> dict[str, int]:
    """For each topic of :func:`graph`, how many subscriptions it has (one per node, the
    recorder's included): what each of its publishers must have matched before the start."""
    return dict(Counter(topic for e in graph(scenario, mode) for topic in e.subscribes))
