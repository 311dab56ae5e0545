"""The ROS parameters of a ``fwds run``'s nodes, from a scenario (pure).

:func:`node_specs` gives one node per car, one leader driver and one controller per follower
(docs/dds_stack.md, "Parameters"), each publisher's gate count taken from the graph of
:mod:`fwds_bringup.launch.graph`. :func:`params_document` gives a node's ROS params file
(``<node>: {ros__parameters: ...}``),
usable by hand: ``python -m <module> --ros-args --params-file FILE -r __node:=<node>``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import yaml

from fwds_bringup.launch.graph import (
    CAR_MODULE,
    CONTROLLER_MODULE,
    LEADER_MODULE,
    LEADER_NODE,
    LINK_MODULE,
    NodeSpec,
    ParamValue,
    broadcasters,
    car_node,
    command_link_node,
    command_linked,
    controller_node,
    followed_robots,
    graph,
    link_node,
    linked,
    posture_link,
    publisher_counts,
    robot_names,
    sources,
    subscription_counts,
)
from fwds_bringup.scenario.scenario import Scenario, gains_of
from fwds_kinematics.chains import FollowChange
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine
from fwds_kinematics.follower import FollowerSpec
from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Profile, Straight
from fwds_kinematics.leader_input import COMMAND_TIMEOUT, STALE_TIMEOUT, stop_decel
from fwds_kinematics.link import COMMAND_STREAMS, LinkSpec
from fwds_kinematics.obstacles import CircleObstacle, Obstacle, PolygonObstacle
from fwds_kinematics.reshape import SlotPlan
from fwds_kinematics.retune import ControllerChange, gain_union, laws_run
from fwds_kinematics.state import RobotParams
from fwds_sim.wire.contract import RunMode
from fwds_sim.wire.qos import DEFAULT_REALTIME, RealtimeQos

MARKER_PERIOD = 0.1
"""Markers every 0.1 s of the run's time (10 Hz, as the batch bag has them)."""


def _counts(topics: tuple[str, ...], counts: Mapping[str, int]) -> list[str]:
    """``topic=N`` for each of ``topics``: how a node's gate parameters list its counts."""
    return [f"{topic}={counts.get(topic, 0)}" for topic in topics]


def link_parameters(spec: LinkSpec) -> dict[str, ParamValue]:
    """``spec`` as the link node's ``link.*`` parameters (:func:`fwds_sim.link_node.
    read_link` reads them back); empty arrays are left out (rcl reads ``[]`` as unset)."""
    jitter = spec.jitter
    params: dict[str, ParamValue] = {
        "link.delay": spec.delay,
        "link.jitter.kind": "none" if jitter is None else jitter.kind.value,
        "link.loss": spec.loss,
        "link.duplicate": spec.duplicate,
        "link.reorder": spec.reorder,
        "link.reorder_delay": spec.reorder_delay,
        "link.corrupt": spec.corrupt,
        "link.corruption": spec.corruption.value,
        "link.seed": spec.seed,
    }
    if jitter is not None:
        params |= {"link.jitter.scale": jitter.scale, "link.jitter.bound": jitter.bound}
    if spec.bursts is not None:
        b = spec.bursts
        params["link.bursts"] = [b.p, b.r, b.loss_good, b.loss_bad]
    if spec.outages:
        params["link.outages"] = [float(t) for window in spec.outages for t in window]
    return params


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


def node_specs(scenario: Scenario, mode: RunMode,
               realtime: RealtimeQos = DEFAULT_REALTIME,
               engine: Engine = DEFAULT_ENGINE) -> tuple[NodeSpec, ...]:
    """Every node of a run of ``scenario`` in ``mode``: the cars (leader first), the leader
    driver, one link node per impaired posture or command link, then one controller per
    follower; in realtime their data topics as ``realtime`` says; the cars, the driver and the
    controllers stepping on ``engine``."""
    formation, timing, rates = scenario.formation, scenario.timing, scenario.rates
    leader = formation.leader
    endpoints = {e.node: e for e in graph(scenario, mode)}
    subscriptions = subscription_counts(scenario, mode)
    publishers = publisher_counts(scenario, mode)
    trusted = sources(scenario, mode)

    def common(robot: str, node: str, rate_hz: float) -> dict[str, ParamValue]:
        return {"robot": robot, "mode": mode.value, "dt": float(timing.dt),
                "rate_hz": float(rate_hz), "realtime_inputs": realtime.reading.value,
                "realtime_depth": realtime.depth,
                "subscribers": _counts(endpoints[node].publishes, subscriptions),
                "publishers": _counts(endpoints[node].subscribes, publishers),
                "sources": [f"{topic}={','.join(trusted[topic])}"
                            for topic in endpoints[node].subscribes if topic in trusted]}

    commanded = command_linked(scenario)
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
        "link": name in commanded,
        "engine": engine.value,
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
        **_obstacles(formation.obstacles),
        "stale_timeout": STALE_TIMEOUT,
        "engine": engine.value,
    })
    impaired = linked(scenario)
    broadcasting = broadcasters(scenario)
    followers_by_name = {f.name: f for f in formation.followers}
    streams = {f.name: i for i, f in enumerate(formation.followers)}
    links = [NodeSpec(link_node(name), LINK_MODULE, {
        **common(name, link_node(name), rates.car_hz),
        "carries": "posture",
        "source": posture_link(scenario, followers_by_name[name]).sent,
        **link_parameters(scenario.links.of(name)),
        "stream": streams[name],
        "stale_timeout": STALE_TIMEOUT,
    }) for name in impaired]
    links += [NodeSpec(command_link_node(name), LINK_MODULE, {
        **common(name, command_link_node(name), rates.controller_hz),
        "carries": "command",
        **link_parameters(scenario.links.command_of(name)),
        "stream": COMMAND_STREAMS + streams[name],
        "stale_timeout": STALE_TIMEOUT,
    }) for name in commanded]
    # Realtime controllers run on their own timers: their step is their period.
    control_dt = (timing.dt * timing.control_every if mode is RunMode.LOCKSTEP
                  else 1.0 / rates.controller_hz)
    controllers = [NodeSpec(controller_node(f.name), CONTROLLER_MODULE, {
        **common(f.name, controller_node(f.name), rates.controller_hz),
        **_robot(f.robot),
        "leader": leader.name,
        **_follows(scenario, f, robots, refollows),
        **_safety(scenario, f),
        "broadcast": f.name in broadcasting,
        "slot.distance": float(f.slot.distance),
        "slot.bearing": float(f.slot.bearing),
        "transition.distance_rate": float(scenario.transition.distance_rate),
        "transition.bearing_rate": float(scenario.transition.bearing_rate),
        **_plan(plan),
        **_retunes(f, retunes),
        **_controller(f),
        "control_dt": float(control_dt),
        "divergence_distance": float(timing.divergence_distance),
        "stale_timeout": STALE_TIMEOUT,
        "max_decel": stop_decel(f.robot),
        "link": f.name in impaired,
        "prediction_horizon": float(scenario.links.prediction_horizon),
        "leader_conflict": scenario.leader_conflict.value,
        "engine": engine.value,
    }) for f, plan, retunes, refollows in zip(
        formation.followers, formation.plans or (None,) * len(formation.followers),
        formation.retunes or ((),) * len(formation.followers),
        formation.refollows or ((),) * len(formation.followers), strict=True)]
    return (*cars, driver, *links, *controllers)


def _retunes(follower: FollowerSpec, changes: tuple[ControllerChange, ...]
             ) -> dict[str, ParamValue]:
    """A follower's controller timeline as its controller's ``retune.*`` arrays (none
    without): at each step every gain of the laws it runs (one its law of that step lacks
    keeps its value) and, if it switches law, the law (``retune.laws``), with the laws it runs
    (``laws``)."""
    if not changes:
        return {}
    laws = laws_run(follower.controller, changes)
    values = gain_union(follower.controller, laws)
    columns: dict[str, list[float]] = {name: [] for name in values}
    for change in changes:
        values.update(gains_of(change.controller))
        for name, column in columns.items():
            column.append(values[name])
    params: dict[str, ParamValue] = {"retune.steps": [change.step for change in changes],
                                     **{f"retune.{name}": column
                                        for name, column in columns.items()}}
    if len(laws) > 1:
        named: list[str] = [_Text(law.value) for law in laws]
        switched: list[str] = [_Text(change.controller.name.value) for change in changes]
        params |= {"laws": named, "retune.laws": switched}
    return params


def _safety(scenario: Scenario, follower: FollowerSpec) -> dict[str, ParamValue]:
    """A follower's safety filter (none without): its settings (``safety.*``), the other
    robots it keeps clear of with their cars, the followers listed after it (which yield to
    it), and the obstacles (``obstacles.*``)."""
    formation = scenario.formation
    spec = formation.safety_filter
    if spec is None:
        return {}
    others = [(formation.leader.name, formation.leader.robot), *(
        (f.name, f.robot) for f in formation.followers if f.name != follower.name)]
    names = [f.name for f in formation.followers]
    robots: list[str] = [_Text(name) for name, _ in others]
    later: list[str] = [_Text(name) for name in names[names.index(follower.name) + 1:]]
    params: dict[str, ParamValue] = {
        "safety.margin": spec.margin, "safety.gamma": spec.gamma,
        "safety.lookahead": spec.lookahead, "safety.hold_time": spec.hold_time,
        "safety.robots": robots,
        "safety.wheelbases": [robot.wheelbase for _, robot in others],
        "safety.wheel_radii": [robot.wheel_radius for _, robot in others],
        "safety.max_speeds": [robot.limits.max_speed for _, robot in others]}
    if later:
        params["safety.later"] = later
    return params | _obstacles(formation.obstacles)


def _obstacles(obstacles: tuple[Obstacle, ...]) -> dict[str, ParamValue]:
    """The obstacles as ``obstacles.*`` arrays (:func:`fwds_sim.ros.params.read_obstacles`;
    none without)."""
    circles = [c for o in obstacles if isinstance(o, CircleObstacle) for c in (o.x, o.y,
                                                                               o.radius)]
    polygons = [o for o in obstacles if isinstance(o, PolygonObstacle)]
    params: dict[str, ParamValue] = {}
    if circles:
        params["obstacles.circles"] = circles
    if polygons:
        params["obstacles.polygons"] = [c for o in polygons for vertex in o.vertices
                                        for c in vertex]
        params["obstacles.polygon_sizes"] = [len(o.vertices) for o in polygons]
    return params


def _follows(scenario: Scenario, follower: FollowerSpec, robots: dict[str, RobotParams],
             changes: tuple[FollowChange, ...]) -> dict[str, ParamValue]:
    """Whom a follower follows (``follows``), every robot it may follow during the run
    (``followable``, with their wheelbases) and its timeline of follows changes
    (``refollow.*``, none without)."""
    followable = followed_robots(scenario, follower)
    robots_later: list[str] = [_Text(change.follows) for change in changes]
    timeline: dict[str, ParamValue] = {} if not changes else {
        "refollow.steps": [change.step for change in changes], "refollow.robots": robots_later}
    names: list[str] = [_Text(r) for r in followable]
    return {"follows": _Text(followable[0]), "followable": names,
            "followable_wheelbases": [float(robots[r].wheelbase) for r in followable],
            **timeline}


def _plan(plan: SlotPlan | None) -> dict[str, ParamValue]:
    """A follower's timeline of slots as its controller's ``events.*`` arrays (none without
    one: an empty list would reach the node as unset)."""
    if plan is None or not plan.changes:
        return {}
    return {"events.steps": [change.step for change in plan.changes],
            "events.distances": [float(change.slot.distance) for change in plan.changes],
            "events.bearings": [float(change.slot.bearing) for change in plan.changes]}


class _Text(str):
    """A string parameter's value, written quoted: rcl reads an unquoted ``nan``, ``yes`` or
    ``1e3`` as a number or a flag, and the node would refuse it."""

    __slots__ = ()


class _ParamsDumper(yaml.SafeDumper):
    pass


_ParamsDumper.add_representer(
    _Text, lambda dumper, text: dumper.represent_scalar("tag:yaml.org,2002:str", text, "'"))


def _quoted(value: object) -> object:
    if isinstance(value, str):
        return _Text(value)
    if isinstance(value, list):
        return [_Text(v) if isinstance(v, str) else v for v in value]
    return value


def params_document(spec: NodeSpec) -> str:
    """``spec``'s ROS params file (:func:`ros_params_yaml` under its node name)."""
    return ros_params_yaml(spec.name, spec.parameters)


def ros_params_yaml(node: str, parameters: Mapping[str, object]) -> str:
    """A ROS params file: ``<node>: {ros__parameters: {...}}``, dotted names nested, string
    values quoted (``node`` may be ``/**``: every node)."""
    nested: dict[str, object] = {}
    for name, value in parameters.items():
        *parents, leaf = name.split(".")
        level = nested
        for parent in parents:
            child = level.setdefault(parent, {})
            assert isinstance(child, dict)
            level = child
        level[leaf] = _quoted(value)
    return yaml.dump({node: {"ros__parameters": nested}}, Dumper=_ParamsDumper,
                     sort_keys=False, default_flow_style=None, width=100)


def write_params(spec: NodeSpec, folder: Path) -> Path:
    """Write ``spec``'s params file as ``folder/<node>.yaml`` and return its path."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{spec.name}.yaml"
    path.write_text(params_document(spec), encoding="utf-8")
    return path
