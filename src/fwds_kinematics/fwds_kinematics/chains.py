"""Chains: whom each follower follows (the leader or another follower), checked and ordered.

A follower holds its eq. (11) slot behind one robot, from that robot's broadcast posture and
inputs: the leader's (:class:`fwds_kinematics.leader.LeaderStep`), or a followed follower's
(:func:`broadcast_motion`: its posture at the step and the command it answers it with). Every
follower must reach the leader by following: no follower follows itself, none is in a cycle.

**Order within a step.** A followed follower's broadcast of step ``k`` carries its command of
step ``k``, so the followers answer in an order where each comes after the robot it follows:
by depth in the chain, ties by index (:func:`answer_order`; deterministic, and the order a
lockstep run over DDS waits in).

**Points.** A shape's points are in the leader's frame (:mod:`fwds_kinematics.shapes`). A
chained follower's slot is taken from its point and its followed robot's point as if that
robot sat on its own point with the leader's heading (:func:`chain_slots`, and back,
:func:`chain_points`): exact on a straight line once the formation holds, which is what a
shape describes.

Sources are indices: :data:`LEADER` for the leader, ``j >= 0`` for follower ``j``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fwds_kinematics.arrays import FloatArray, IntArray
from fwds_kinematics.follower import FollowerSpec
from fwds_kinematics.formation import LeaderMotion, Slot
from fwds_kinematics.models import MODELS
from fwds_kinematics.reshape import check_step_order
from fwds_kinematics.shapes import point_slot, slot_point
from fwds_kinematics.state import DriveInput, Posture, RobotParams

LEADER = -1
"""The source index of the leader."""


class ChainError(ValueError):
    """A follows relation that does not reach the leader from every follower; ``follower``
    names the first follower at fault (its index without names)."""

    def __init__(self, message: str, follower: str) -> None:
        super().__init__(message)
        self.follower = follower


@dataclass(frozen=True)
class FollowChange:
    """Follower from step ``step`` on follows the robot named ``follows``."""

    step: int
    follows: str


def sources_of(leader: str, followers: Sequence[str], follows: Sequence[str]) -> tuple[int, ...]:
    """Each follower's source index from the name it follows (:class:`ChainError` for an
    unknown name, a follower following itself, or a cycle)."""
    index = {name: i for i, name in enumerate(followers)}
    sources = []
    for name, followed in zip(followers, follows, strict=True):
        if followed == name:
            raise ChainError(f"{name} follows itself", name)
        if followed != leader and followed not in index:
            raise ChainError(f"{name} follows {followed!r}, which is neither the leader "
                             f"({leader}) nor a follower ({', '.join(followers)})", name)
        sources.append(LEADER if followed == leader else index[followed])
    answer_order(sources, followers)
    return tuple(sources)


def answer_order(sources: Sequence[int], names: Sequence[str] = ()) -> tuple[int, ...]:
    """The followers in the order they answer a step: by depth, ties by index
    (:class:`ChainError` naming the cycle if some follower does not reach the leader)."""
    depths = [_depth(i, sources, names) for i in range(len(sources))]
    return tuple(sorted(range(len(sources)), key=lambda i: (depths[i], i)))


def _depth(i: int, sources: Sequence[int], names: Sequence[str]) -> int:
    seen = [i]
    while sources[seen[-1]] != LEADER:
        followed = sources[seen[-1]]
        if followed in seen:
            cycle = [names[j] if names else str(j)
                     for j in [*seen[seen.index(followed):], followed]]
            raise ChainError("a cycle in follows: " + " -> ".join(cycle), cycle[0])
        seen.append(followed)
    return len(seen)


def check_followable(followable: dict[str, set[str]]) -> None:
    """Refuse (:class:`ChainError`) robots that may follow one another during a run: each
    follower's ``followable`` set (every robot it follows at some time) taken together must
    have no cycle, so that no choice among them while running can close one."""
    done: set[str] = set()

    def visit(name: str, path: list[str]) -> None:
        if name in path:
            cycle = [*path[path.index(name):], name]
            raise ChainError("robots that may follow one another: " + " -> ".join(cycle),
                             cycle[0])
        if name in done:
            return
        for followed in sorted(followable.get(name, ())):
            visit(followed, [*path, name])
        done.add(name)

    for name in sorted(followable):
        visit(name, [])


def source_table(sources: Sequence[int], changes: Sequence[Sequence[tuple[int, int]]],
                 steps: int) -> IntArray:
    """Each follower's source at each step ``0..steps``: ``(steps + 1, F)``, from the initial
    ``sources`` and, per follower, ``(step, source)`` changes in step order."""
    table = np.tile(np.asarray(sources, dtype=np.int64), (steps + 1, 1))
    for i, follower_changes in enumerate(changes):
        check_step_order([step for step, _ in follower_changes], "follows changes")
        for step, source in follower_changes:
            table[step:, i] = source
    return table


def order_table(table: IntArray) -> IntArray:
    """:func:`answer_order` of every row of a :func:`source_table`, each distinct row's once
    (a run has a handful: one per follows change)."""
    distinct, where = np.unique(table, axis=0, return_inverse=True)
    orders = np.asarray([answer_order(tuple(int(v) for v in row)) for row in distinct],
                        dtype=np.int64).reshape(distinct.shape)
    return orders[np.asarray(where).reshape(-1)]


def broadcast_motion(robot: RobotParams, posture: Posture, command: DriveInput) -> LeaderMotion:
    """What a followed robot tells its followers at a step: its posture and the command it
    answers it with (after its limits), as a front-point speed (0 while jammed) and a
    steering rate, as the leader's driver does."""
    model = MODELS[robot.model]
    jammed = model.jammed(posture.phi, command.nu, robot.limits.jam_angle)
    speed = np.where(jammed, 0.0, model.front_speed(command.nu, posture.phi))
    return LeaderMotion(posture, speed, command.omega, robot.wheelbase, robot.model)


def chain_points(slots: Sequence[Slot], sources: Sequence[int]) -> FloatArray:
    """Each follower's point in the leader's frame, ``(F, 2)`` (see the module)."""
    points = np.zeros((len(slots), 2))
    for i in answer_order(sources):
        base = np.zeros(2) if sources[i] == LEADER else points[sources[i]]
        points[i] = base + np.asarray(slot_point(slots[i]))
    return points


def chain_slots(points: FloatArray, sources: Sequence[int]) -> list[Slot]:
    """The slots that put each follower on its point of the leader's frame (``(F, 2)``),
    each behind its own source (see the module)."""
    slots = []
    for i, source in enumerate(sources):
        base = np.zeros(2) if source == LEADER else points[source]
        x, y = points[i] - base
        slots.append(point_slot(float(x), float(y)))
    return slots


def follower_sources(leader: str, followers: Sequence[FollowerSpec]) -> tuple[int, ...]:
    """:func:`sources_of` the followers' own ``follows`` (None: the leader)."""
    return sources_of(leader, [spec.name for spec in followers],
                      [spec.follows or leader for spec in followers])
