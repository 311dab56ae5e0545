"""Which nodes share an OS process (pure): ``fwds run --layout``.

``per-node``: one process per node (each ``python -m <module>``). ``per-robot``: a robot's
nodes in one process (a follower's car, controller and link nodes; the leader's car with the
driver). ``single``: every node in one. A layout file names the processes itself::

    processes:
      leader: [car_leader, leader_driver]
      followers: [car_follower1, controller_follower1, car_follower2, controller_follower2]

and must place every node of the run exactly once. A process of several nodes runs them on one
executor (:mod:`fwds_bringup.dds.container`); the recorder stays in the orchestrator.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from fwds_bringup.launch.graph import NodeSpec
from fwds_kinematics.errors import ConfigError
from fwds_sim.wire.contract import ROS_NAME, RunMode

SINGLE_PROCESS = "nodes"
"""The name of the one process of the ``single`` layout."""


class Layout(enum.Enum):
    """The shipped layouts."""

    PER_NODE = "per-node"
    PER_ROBOT = "per-robot"
    SINGLE = "single"


LOCKSTEP_SINGLE_MAX = 20
"""Followers up to which :func:`fastest` puts every node in one process in lockstep."""
REALTIME_PER_NODE_MAX = 2
"""Followers up to which :func:`fastest` keeps one process per node in realtime."""


def fastest(mode: RunMode, followers: int) -> Layout:
    """The shipped layout ``benchmarks/bench_scale.py`` measured fastest for a run of
    ``mode`` with ``followers`` followers on a 2-core machine (docs/performance.md, "Scale:
    followers and layouts", the nodes on the compiled kernels): in lockstep one process up to
    20 followers (1.3-1.6x one process per node), a process per robot beyond (with 50, one
    process never opened the start gate; a process per robot ran); in realtime one process per
    node up to 2 followers (the lowest p99 latency), one process beyond (the only layout that
    carries 10 followers, at a third of the CPU per robot of one process per node)."""
    if mode is RunMode.LOCKSTEP:
        return Layout.SINGLE if followers <= LOCKSTEP_SINGLE_MAX else Layout.PER_ROBOT
    return Layout.PER_NODE if followers <= REALTIME_PER_NODE_MAX else Layout.SINGLE


@dataclass(frozen=True)
class Process:
    """One OS process of a run: its name (its log is ``logs/<name>.log``) and its nodes."""

    name: str
    nodes: tuple[NodeSpec, ...]


def processes(specs: Sequence[NodeSpec], layout: Layout | Mapping[str, Sequence[str]]
              ) -> tuple[Process, ...]:
    """``specs`` placed in processes as ``layout`` says (a mapping: process name -> node
    names, already checked by :func:`read_layout`), in the order of their first node."""
    if layout is Layout.PER_NODE:
        return tuple(Process(spec.name, (spec,)) for spec in specs)
    if layout is Layout.SINGLE:
        return (Process(SINGLE_PROCESS, tuple(specs)),)
    if layout is Layout.PER_ROBOT:
        groups: dict[str, list[NodeSpec]] = {}
        for spec in specs:
            groups.setdefault(str(spec.parameters["robot"]), []).append(spec)
        return tuple(Process(robot, tuple(nodes)) for robot, nodes in groups.items())
    by_name = {spec.name: spec for spec in specs}
    return tuple(Process(name, tuple(by_name[node] for node in nodes))
                 for name, nodes in layout.items())


def read_layout(path: Path, specs: Sequence[NodeSpec]) -> dict[str, list[str]]:
    """A layout file's processes, checked against the run's nodes ``specs``: every node
    placed once, nothing else; :class:`ConfigError` naming the file and the field."""
    source = str(path)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as error:
        raise ConfigError(source, "(file)", "a readable YAML layout file",
                          str(error).splitlines()[0]) from None
    found = document.get("processes") if isinstance(document, dict) else None
    if not isinstance(found, dict) or not found:
        raise ConfigError(source, "processes", "a mapping of process names to node lists",
                          found)
    nodes = [spec.name for spec in specs]
    placed: dict[str, str] = {}
    for name, members in found.items():
        field = f"processes.{name}"
        if not isinstance(name, str) or not ROS_NAME.fullmatch(name):
            raise ConfigError(source, field, "a process name of letters, digits and "
                              "underscores, starting with a letter", name)
        if not isinstance(members, list) or not members:
            raise ConfigError(source, field, "a non-empty list of node names", members)
        for node in members:
            if node not in nodes:
                raise ConfigError(source, field, "nodes of the run: " + ", ".join(nodes), node)
            if node in placed:
                raise ConfigError(source, field, f"each node once ({node} is already in "
                                  f"processes.{placed[node]})", node)
            placed[node] = name
    missing = [node for node in nodes if node not in placed]
    if missing:
        raise ConfigError(source, "processes", "every node of the run placed", missing)
    return {name: list(members) for name, members in found.items()}
