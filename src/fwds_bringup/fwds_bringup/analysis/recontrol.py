"""The pure part of ``fwds recontrol``: its plan from a bag, and the comparison.

:func:`plan` reads and checks everything a recontrol run needs from a bag of ``fwds sim`` or of
a lockstep ``fwds run`` (the scenario in its metadata, the recorded inputs of every step, the
recorded commands and controller states) before any DDS starts; :func:`compare` makes
``comparison.json`` (:class:`Comparison`, docs/comparison.schema.json) from what the new
controller answered; :func:`summary_table` says it in a few lines. The shell that drives the
controller over DDS is :mod:`fwds_bringup.dds.recontrol`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict, cast

import numpy as np

from fwds_bringup.analysis.metrics import held_time, max_abs, rms
from fwds_bringup.analysis.run_data import state_fields
from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.bag.keys import SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_bringup.bag.reader import Bag, read_bag
from fwds_bringup.launch.graph import NodeSpec, controller_node, followed_robots
from fwds_bringup.launch.params import node_specs
from fwds_bringup.scenario.scenario import (
    Scenario,
    controller_document,
    default_controller,
    gains_of,
    parse_scenario,
)
from fwds_kinematics.controllers import LAWS, ControllerName
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.follower import ControllerSpec, FollowerSpec
from fwds_kinematics.reference import ReferenceKind
from fwds_sim.wire.contract import (
    DIAGNOSTICS_TOPIC,
    JOINT_STATE_TYPE,
    LEADER_POSTURE_TOPIC,
    ODOMETRY_TYPE,
    ControllerKey,
    RunMode,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.controller_state import read_state_columns
from fwds_sim.wire.errors import BadMessageError
from fwds_sim.wire.time import NS_PER_S, first_stamp_ns, nanoseconds

OPEN_LOOP = ("open loop: the follower's states are the recorded ones; the new commands do not "
             "move it")
"""What recontrol is, said with its comparison."""


@dataclass(frozen=True)
class Step:
    """One lockstep step's recorded inputs: k, ``t_k`` (ns) and the CDR bytes."""

    k: int
    stamp_ns: int
    posture: bytes
    odom: bytes
    joints: bytes


@dataclass(frozen=True)
class StatusSample:
    """What the comparison reads from one controller state: stamp (ns), whether a limit cut
    a command it sent (not while stopped by the divergence guard), frame switches so far."""

    stamp_ns: int
    saturated: bool
    frame_switches: int


@dataclass(frozen=True)
class Plan:
    """Everything a recontrol run needs, checked: the source bag, the follower, the recorded
    and the new controller, the scenario with the new one, its node and the steps."""

    bag: Path
    follower: str
    recorded: ControllerSpec
    controller: ControllerSpec
    scenario: Scenario
    """The bag's scenario with the follower on :attr:`controller` (its text too)."""
    node: NodeSpec
    steps: tuple[Step, ...]
    total_steps: int
    """Steps the scenario has (0..steps): more than :attr:`steps` in a bag cut short."""
    recorded_commands: Mapping[int, bytes]
    """The follower's recorded ``cmd_drive`` by stamp (ns)."""
    recorded_statuses: tuple[StatusSample, ...]


def override(recorded: ControllerSpec, controller: ControllerName | None,
             gains: Sequence[tuple[str, str]], reference: ReferenceKind | None
             ) -> ControllerSpec:
    """The new controller: ``controller`` at its default gains and reference (as ``fwds run
    --controller`` gives it), else the recorded one; then ``gains`` (name, value text) and
    ``reference`` over it. A :class:`ConfigError` names a gain the law lacks or a bad value."""
    spec = recorded if controller is None else default_controller(controller)
    current = gains_of(spec)
    names = list(current)
    values: dict[str, float] = {}
    for name, text in gains:
        if name not in names:
            raise ConfigError("--gain", name, f"a gain of {spec.name.value}: {', '.join(names)}",
                              name)
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise ConfigError("--gain", name, "a finite number > 0", text)
        values[name] = value
    return ControllerSpec(spec.name, LAWS[spec.name].gains_type(**{**current, **values}),
                          reference if reference is not None else spec.reference)


RECONTROL_NODE = "fwds_recontrol"
"""The node of this process: it feeds the controller its inputs and records its outputs."""


def controller_params(scenario: Scenario, follower: str) -> NodeSpec:
    """``follower``'s controller node exactly as ``fwds run`` (lockstep) makes it, with the
    start gate counted for this graph: one publisher of each input (this process) and one
    subscription of each output (this process); its guarded posture comes from this
    process."""
    name = controller_node(follower)
    (spec,) = [s for s in node_specs(scenario, RunMode.LOCKSTEP) if s.name == name]
    inputs = (LEADER_POSTURE_TOPIC, odom_topic(follower), joint_states_topic(follower))
    return dataclasses.replace(spec, parameters={
        **spec.parameters,
        "subscribers": [f"{cmd_drive_topic(follower)}=1",
                        f"{controller_state_topic(follower)}=1", f"{DIAGNOSTICS_TOPIC}=1"],
        "publishers": [f"{topic}=1" for topic in inputs],
        "sources": [f"{LEADER_POSTURE_TOPIC}=/{RECONTROL_NODE}"],
        # Alone, it broadcasts to no one.
        "broadcast": False})


def _by_stamp(bag: Bag, topic: str, msgtype: str) -> dict[int, bytes]:
    """``topic``'s messages by stamp (ns); a :class:`BagError` if the bag lacks it."""
    if topic not in {t.name for t in bag.topics}:
        raise BagError(bag.path, f"no {topic} topic in the bag")
    found: dict[int, bytes] = {}
    for message in bag.messages:
        if message.topic == topic:
            stamp = first_stamp_ns(message.raw, msgtype)
            assert stamp is not None  # every type read here has a header
            found.setdefault(stamp, message.raw)
    return found


def lockstep_steps(bag: Bag, follower: str, dt: float) -> tuple[Step, ...]:
    """The steps k = 0, 1, ... whose three inputs the bag holds at ``t_k``, up to the first
    missing one. A :class:`BagError` if step 0 is not there: the stamps are not ``k dt``
    (a realtime bag) or the bag is empty of them."""
    postures = _by_stamp(bag, LEADER_POSTURE_TOPIC, JOINT_STATE_TYPE)
    odometry = _by_stamp(bag, odom_topic(follower), ODOMETRY_TYPE)
    joints = _by_stamp(bag, joint_states_topic(follower), JOINT_STATE_TYPE)
    steps = []
    for k in range(len(postures)):
        stamp = nanoseconds(k * dt)
        if not (stamp in postures and stamp in odometry and stamp in joints):
            break
        steps.append(Step(k, stamp, postures[stamp], odometry[stamp], joints[stamp]))
    if not steps:
        first = min(postures, default=None)
        raise BagError(bag.path, f"no leader posture, {follower} odometry and joint states "
                       f"stamped t_0 = 0 (first posture stamp: {first} ns): recontrol needs "
                       "a bag of fwds sim or of a lockstep fwds run, stamped k dt")
    return tuple(steps)


def statuses(raws: Sequence[bytes]) -> tuple[StatusSample, ...]:
    """A follower's controller states (its ``controller_state`` messages), by stamp."""
    columns = read_state_columns(raws, state_fields)
    # Stopped by the guard the command is zero: not saturated (as metrics.json).
    saturated = columns.flags(ControllerKey.SATURATED) & ~columns.flags(ControllerKey.DIVERGED)
    found = [StatusSample(int(stamp), bool(cut), int(switches)) for stamp, cut, switches in zip(
        columns.stamps_ns.tolist(), saturated.tolist(),
        columns.counts(ControllerKey.FRAME_SWITCHES).tolist(), strict=True)]
    return tuple(sorted(found, key=lambda s: s.stamp_ns))


def read_scenario(bag: Bag) -> Scenario:
    """The scenario in the bag's metadata; a :class:`BagError` if it has none."""
    text = bag.custom_data.get(SCENARIO_KEY)
    if text is None:
        raise BagError(bag.path, f"its metadata has no {SCENARIO_KEY} in custom_data (the "
                       "scenario that fwds sim and fwds run write there): recontrol needs it")
    return parse_scenario(text, f"{bag.path} ({SCENARIO_KEY})",
                          bag.custom_data.get(SCENARIO_NAME_KEY, "scenario"))


def plan(bag_path: Path, follower: str, controller: ControllerName | None = None,
         gains: Sequence[tuple[str, str]] = (), reference: ReferenceKind | None = None) -> Plan:
    """Read and check everything: :class:`BagError` for a bag that cannot serve,
    :class:`ConfigError` for an unknown follower or a bad gain."""
    bag = read_bag(bag_path)
    scenario = read_scenario(bag)
    followers: dict[str, FollowerSpec] = {f.name: f for f in scenario.formation.followers}
    if follower not in followers:
        raise ConfigError(str(bag_path), "--follower",
                          f"a follower of the bag's scenario: {', '.join(followers)}", follower)
    if follower in scenario.links.impaired:
        # The controller would get the leader's postures as sent, not what its link let by.
        raise ConfigError(str(bag_path), "--follower", "a follower whose links were perfect "
                          "(recontrol feeds it the recorded leader postures directly)", follower)
    if followed_robots(scenario, followers[follower]) != (scenario.formation.leader.name,):
        raise ConfigError(str(bag_path), "--follower", "a follower that follows the leader "
                          "throughout (recontrol feeds it the recorded leader postures)",
                          follower)
    recorded = followers[follower].controller
    spec = override(recorded, controller, gains, reference)
    changed = scenario.with_controller(spec, follower)
    timing = scenario.timing
    topic = controller_state_topic(follower)
    try:
        recorded_statuses = statuses([m.raw for m in bag.messages if m.topic == topic])
    except BadMessageError as error:
        raise BagError(bag_path, f"a {topic} message cannot be read: {error.detail}"
                       ) from error
    return Plan(bag_path, follower, recorded, spec, changed, controller_params(changed, follower),
                lockstep_steps(bag, follower, timing.dt), timing.steps + 1,
                _by_stamp(bag, cmd_drive_topic(follower), JOINT_STATE_TYPE), recorded_statuses)


# --- the comparison (pure) -------------------------------------------------------------------


def _velocities(raws: Mapping[int, bytes], stamps: Sequence[int]) -> dict[str, list[float]]:
    """Each joint's velocity (rad/s) in the commands at ``stamps``, by joint name."""
    columns: dict[str, list[float]] = {}
    for stamp in stamps:
        message = cast(Any, TYPESTORE.deserialize_cdr(raws[stamp], JOINT_STATE_TYPE))
        for name, velocity in zip(message.name, message.velocity, strict=True):
            columns.setdefault(str(name), []).append(float(velocity))
    return columns


def _saturation_time(samples: Sequence[StatusSample]) -> float:
    """Time (s) saturated, each status held until the next (as metrics.json measures it)."""
    return held_time(np.array([s.stamp_ns for s in samples], dtype=np.float64) / NS_PER_S,
                     np.array([s.saturated for s in samples], dtype=np.bool_))


def _controller_entry(spec: ControllerSpec, samples: Sequence[StatusSample]
                      ) -> ControllerEntry:
    document = controller_document(spec)
    return {"name": str(document["name"]), "reference": str(document["reference"]),
            "gains": {str(k): float(v) for k, v in dict(document["gains"]).items()},
            "saturation_time_s": _saturation_time(samples),
            "frame_switches": samples[-1].frame_switches if samples else 0}


def compare(plan: Plan, commands: Mapping[int, bytes],
            new_statuses: Sequence[StatusSample]) -> Comparison:
    """comparison.json: per command joint (rad/s) the max and rms of new - recorded over the
    steps both answered; each controller's saturation time (s) and frame switches over them."""
    stamps = [s.stamp_ns for s in plan.steps
              if s.stamp_ns in commands and s.stamp_ns in plan.recorded_commands]
    new, old = _velocities(commands, stamps), _velocities(plan.recorded_commands, stamps)
    joints: dict[str, JointComparison] = {}
    for name, values in new.items():
        difference = np.asarray(values) - np.asarray(old[name])
        joints[name] = {"max_abs_difference": max_abs(difference),
                        "rms_difference": rms(difference),
                        "max_abs_recorded": max_abs(np.asarray(old[name])),
                        "max_abs_new": max_abs(np.asarray(values))}
    last = stamps[-1] if stamps else -1
    return {
        "bag": str(plan.bag),
        "scenario": plan.scenario.name,
        "follower": plan.follower,
        "loop": OPEN_LOOP,
        "dt_s": plan.scenario.timing.dt,
        "steps": len(stamps),
        "steps_in_scenario": plan.total_steps,
        "recorded": _controller_entry(plan.recorded, [s for s in plan.recorded_statuses
                                                      if s.stamp_ns <= last]),
        "new": _controller_entry(plan.controller, new_statuses),
        "command_unit": "rad/s",
        "commands": joints,
    }


def _shown(value: float | None, spec: str) -> str:
    """``value`` formatted by ``spec``, or a dash right-aligned as wide for None."""
    return "-".rjust(int(spec.split(".")[0])) if value is None else format(value, spec)


def summary_table(comparison: Comparison) -> str:
    """The comparison in a few lines, for the terminal."""
    recorded, new = comparison["recorded"], comparison["new"]
    lines = [f"{comparison['follower']}: {new['name']} ({new['reference']}) against the recorded "
             f"{recorded['name']} ({recorded['reference']}), {comparison['steps']} steps; "
             f"{comparison['loop']}",
             f"{'joint':<14} {'max|new-rec|':>13} {'rms(new-rec)':>13} {'max|rec|':>9} "
             f"{'max|new|':>9}  (rad/s)"]
    for joint, entry in comparison["commands"].items():
        lines.append(f"{joint:<14} {_shown(entry['max_abs_difference'], '13.3e')} "
                     f"{_shown(entry['rms_difference'], '13.3e')} "
                     f"{_shown(entry['max_abs_recorded'], '9.3f')} "
                     f"{_shown(entry['max_abs_new'], '9.3f')}")
    lines.append(f"{'':<14} {'recorded':>13} {'new':>13}")
    lines.append(f"{'saturated [s]':<14} {recorded['saturation_time_s']:>13.3f} "
                 f"{new['saturation_time_s']:>13.3f}")
    lines.append(f"{'frame switches':<14} {recorded['frame_switches']:>13d} "
                 f"{new['frame_switches']:>13d}")
    return "\n".join(lines)


# --- comparison.json (docs/comparison.schema.json) --------------------------------------------


class ControllerEntry(TypedDict):
    """One side of the comparison: the law, its reference and gains, and over the steps
    compared its saturation time (s, as metrics.json measures it) and frame switches."""

    name: str
    reference: str
    gains: dict[str, float]
    saturation_time_s: float
    frame_switches: int


class JointComparison(TypedDict):
    """One command joint (rad/s) over the steps both answered; None where there is no finite
    sample."""

    max_abs_difference: float | None
    rms_difference: float | None
    max_abs_recorded: float | None
    max_abs_new: float | None


class Comparison(TypedDict):
    """comparison.json: what the new controller commands beside the recorded one."""

    bag: str
    scenario: str
    follower: str
    loop: str
    dt_s: float
    steps: int
    steps_in_scenario: int
    recorded: ControllerEntry
    new: ControllerEntry
    command_unit: str
    commands: dict[str, JointComparison]


