"""``fwds recontrol BAG --follower NAME``: a recorded run's inputs into a fresh controller.

The offline comparison of controllers on recorded data. The bag (of ``fwds sim`` or a lockstep
``fwds run``) gives the scenario (its metadata's ``fwds.scenario``), the leader's posture and
the follower's odometry and joint states at every step. One new follower controller process
is started with the parameters ``fwds run`` gives that follower (:mod:`node_params`), its law,
gains or reference replaced if asked, and driven in lockstep: for each step k the recorded
``/formation/leader_posture``, ``/<follower>/odom`` and ``/<follower>/joint_states`` stamped
``t_k`` (their recorded bytes), then its ``/<follower>/cmd_drive`` answering ``t_k`` is
awaited. It is **open loop**: the follower's states are the recorded ones, so the new commands
do not move it; what is compared is what each controller commands from the same states.

DIR gets ``bag/`` (the inputs as published, the new commands, the new controller's
``controller_state`` and ``/diagnostics`` and the start gate's ``/fwds/ready`` and
``/fwds/start``, at their sim-time stamps like a lockstep ``fwds run``; the scenario with
the override in its metadata), ``comparison.json`` (:func:`compare`), ``params/`` and ``logs/``.

The planning (:func:`plan`, :func:`compare`) is pure and needs no DDS; :func:`recontrol` is
the shell.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import signal
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from fwds_bringup.analysis.metrics import held_time, max_abs, rms
from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.bag.keys import SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_bringup.bag.reader import Bag, read_bag
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.dds.bag_recorder import SLICE, BagRecorder
from fwds_bringup.dds.errors import ChildExitedError, RecontrolFailedError
from fwds_bringup.dds.lockstep import step_stamp
from fwds_bringup.dds.orchestrator import Status, node_child
from fwds_bringup.dds.processes import Children, log_tail
from fwds_bringup.dds.recorder import GATE_TIMEOUT
from fwds_bringup.dds.session import StopRequest, confined, prepare_run_directory, stop_on_signals
from fwds_bringup.launch.graph import NodeSpec, Topic, controller_node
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
from fwds_sim.ros.qos import DATA_QOS, GATE_QOS
from fwds_sim.wire.contract import (
    DIAGNOSTIC_ARRAY_TYPE,
    DIAGNOSTICS_TOPIC,
    HEADER_TYPE,
    JOINT_STATE_TYPE,
    LEADER_POSTURE_TOPIC,
    ODOMETRY_TYPE,
    READY_TOPIC,
    START_TOPIC,
    STRING_TYPE,
    RunMode,
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.controller_state import read_controller_state
from fwds_sim.wire.errors import BadMessageError
from fwds_sim.wire.qos import QosKind
from fwds_sim.wire.time import NS_PER_S, first_stamp_ns

SOURCE_KEY = "fwds.recontrol.source"
"""``custom_data`` key of the new bag: the path of the bag its inputs came from."""
STEP_TIMEOUT = 10.0
"""Wall time (s) the controller has to answer one step before the run fails."""
OPEN_LOOP = ("open loop: the follower's states are the recorded ones; the new commands do not "
             "move it")



# --- the plan (pure) -------------------------------------------------------------------------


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
        "sources": [f"{LEADER_POSTURE_TOPIC}=/{RECONTROL_NODE}"]})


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
        stamp = step_stamp(k, dt)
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
    found = []
    for raw in raws:
        state = read_controller_state(raw)
        # Stopped by the guard the command is zero: not saturated (as metrics.json).
        found.append(StatusSample(state.stamp_ns, state.saturated and not state.diverged,
                                  state.frame_switches))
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


def _controller_entry(spec: ControllerSpec, samples: Sequence[StatusSample]) -> dict[str, Any]:
    return {**controller_document(spec),
            "saturation_time_s": _saturation_time(samples),
            "frame_switches": samples[-1].frame_switches if samples else 0}


def compare(plan: Plan, commands: Mapping[int, bytes],
            new_statuses: Sequence[StatusSample]) -> dict[str, Any]:
    """comparison.json: per command joint (rad/s) the max and rms of new - recorded over the
    steps both answered; each controller's saturation time (s) and frame switches over them."""
    stamps = [s.stamp_ns for s in plan.steps
              if s.stamp_ns in commands and s.stamp_ns in plan.recorded_commands]
    new, old = _velocities(commands, stamps), _velocities(plan.recorded_commands, stamps)
    joints = {}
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


def summary_table(comparison: Mapping[str, Any]) -> str:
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


# --- the shell: one controller process, driven over DDS ---------------------------------------


@dataclass(frozen=True)
class RecontrolResult:
    """How a recontrol run ended (``Status.OK``, ``FAILED`` or ``INTERRUPTED``), the new bag,
    the comparison (when it ran to the end) and the stopping signal (if one did)."""

    status: Status
    bag: Path
    comparison: dict[str, Any] | None = None
    signal: int | None = None


class _Driver:
    """This process's node: publishes the recorded inputs step by step, records them with the
    controller's answers (a :class:`BagRecorder`), and runs the start gate."""

    def __init__(self, plan: Plan, bag: Path, domain_id: int) -> None:
        follower = plan.follower
        self.node_name = plan.node.name
        self.commands: dict[int, bytes] = {}
        self.states: list[bytes] = []
        self.ready = False
        self._step_ns = 0
        self._cmd = Topic(cmd_drive_topic(follower), JOINT_STATE_TYPE, QosKind.DATA)
        self._state = Topic(controller_state_topic(follower), JOINT_STATE_TYPE, QosKind.DATA)
        self._inputs = (Topic(LEADER_POSTURE_TOPIC, JOINT_STATE_TYPE, QosKind.DATA),
                        Topic(odom_topic(follower), ODOMETRY_TYPE, QosKind.DATA),
                        Topic(joint_states_topic(follower), JOINT_STATE_TYPE, QosKind.DATA))
        self._start_topic = Topic(START_TOPIC, HEADER_TYPE, QosKind.GATE)
        self.recorder = BagRecorder(
            (self._cmd, self._state,
             Topic(DIAGNOSTICS_TOPIC, DIAGNOSTIC_ARRAY_TYPE, QosKind.DATA),
             Topic(READY_TOPIC, STRING_TYPE, QosKind.GATE)),
            bag, domain_id, node_name=RECONTROL_NODE,
            custom_data={SCENARIO_KEY: plan.scenario.text,
                         SCENARIO_NAME_KEY: plan.scenario.name, SOURCE_KEY: str(plan.bag)},
            log_time=self._log_time, on_message=self._on_message)
        try:
            node = self.recorder.node
            classes = (JointState, Odometry, JointState)
            self._publishers = [node.create_publisher(cls, topic.name, DATA_QOS)
                                for cls, topic in zip(classes, self._inputs, strict=True)]
            self._start = node.create_publisher(Header, START_TOPIC, GATE_QOS)
        except BaseException:
            self.recorder.close()
            raise

    def close(self) -> None:
        """Leave DDS and close the bag."""
        self.recorder.close()

    def _log_time(self, topic: Topic, raw: bytes, _received: int) -> int:
        stamp = first_stamp_ns(raw, topic.msgtype)
        return self._step_ns if stamp is None else stamp

    def _on_message(self, topic: Topic, raw: bytes, _received: int) -> None:
        if topic.name == READY_TOPIC:
            name = cast(Any, TYPESTORE.deserialize_cdr(raw, STRING_TYPE)).data
            self.ready = self.ready or name == self.node_name
        elif topic.name == self._cmd.name:
            stamp = first_stamp_ns(raw, topic.msgtype)
            assert stamp is not None
            self.commands[stamp] = raw
        elif topic.name == self._state.name:
            self.states.append(raw)

    def can_start(self) -> bool:
        """The gate can open: the controller is ready, and every input publisher and output
        subscription here has matched it."""
        return self.ready and all(p.get_subscription_count() >= 1 for p in self._publishers) and (
            all(s.get_publisher_count() >= 1 for s in self.recorder.subscriptions.values()))

    def answered(self, stamp_ns: int) -> bool:
        """The controller's command stamped ``stamp_ns`` (ns) is in."""
        return stamp_ns in self.commands

    def open_gate(self) -> None:
        """Publish ``/fwds/start`` (stamp 0, lockstep), recorded too."""
        header = Header()
        self._start.publish(header)
        self.recorder.write(self._start_topic, 0, serialize_message(header))

    def publish(self, step: Step) -> None:
        """Step ``step``'s recorded inputs, published and recorded at ``t_k``."""
        self._step_ns = step.stamp_ns
        for publisher, topic, raw in zip(self._publishers, self._inputs,
                                         (step.posture, step.odom, step.joints), strict=True):
            publisher.publish(raw)
            self.recorder.write(topic, step.stamp_ns, raw)


def _wait(driver: _Driver, done: Callable[[], bool], children: Children, stop: StopRequest,
          timeout: float, failure: str, log: Path) -> None:
    """Spin until ``done()`` or a stop; after ``timeout`` (s) without it, fail with
    ``failure`` and the controller's last log lines; a controller that exits fails too."""
    end = time.monotonic() + timeout
    while not done() and stop.signal is None:
        if time.monotonic() > end:
            raise RecontrolFailedError(f"{failure}; its last log lines ({log}):\n"
                                       f"{log_tail(log)}")
        driver.recorder.spin(SLICE)
        children.check()


def _drive(plan: Plan, bag: Path, domain: int, children: Children, log: Path,
           stop: StopRequest, step_timeout: float) -> tuple[dict[int, bytes], list[bytes]]:
    driver = _Driver(plan, bag, domain)
    try:
        _wait(driver, driver.can_start, children, stop, GATE_TIMEOUT,
              f"start gate: {plan.node.name} not ready and matched after {GATE_TIMEOUT:g} s",
              log)
        if stop.signal is None:
            driver.open_gate()
            print(f"fwds recontrol: {plan.node.name} ready; driving {len(plan.steps)} steps",
                  flush=True)
        started = time.monotonic()
        for step in plan.steps:
            if stop.signal is not None:
                break
            driver.publish(step)
            _wait(driver, functools.partial(driver.answered, step.stamp_ns), children, stop,
                  step_timeout, f"{plan.node.name} did not answer step {step.k} (t = "
                  f"{step.stamp_ns / NS_PER_S:g} s) within {step_timeout:g} s", log)
        if stop.signal is None:
            seconds = time.monotonic() - started
            print(f"fwds recontrol: {len(plan.steps)} steps in {seconds:.2f} s "
                  f"({len(plan.steps) / seconds:,.0f} steps/s)", flush=True)
            # Its state of the last step follows the last command.
            driver.recorder.drain()
        return dict(driver.commands), list(driver.states)
    finally:
        driver.close()


def recontrol(plan: Plan, out: Path, domain_id: int | None = None, *, overwrite: bool = False,
              step_timeout: float = STEP_TIMEOUT) -> RecontrolResult:
    """Run ``plan`` into ``out`` (see the module docstring); ``domain_id`` default: a free
    one. Prints the summary; the comparison is in the result and ``out/comparison.json``."""
    run_dir = RunDirectory(out)
    domain, env = prepare_run_directory(run_dir, overwrite, domain_id, 2, run_dir.comparison)
    child = node_child(plan.node, run_dir)
    log = child.log
    bag = run_dir.bag
    stop = StopRequest()
    print(f"fwds recontrol: {plan.follower} of {plan.bag} on {plan.controller.name.value}, "
          f"ROS_DOMAIN_ID={domain}; {OPEN_LOOP}", flush=True)
    with stop_on_signals(stop), confined(env):
        children = Children(domain)
        try:
            children.start(child, env)  # before this process's own DDS participant
            commands, states = _drive(plan, bag, domain, children, log, stop, step_timeout)
        except (ChildExitedError, RecontrolFailedError) as error:
            print(f"fwds: failed: {error}\nbag (cut short): {bag}", file=sys.stderr, flush=True)
            return RecontrolResult(Status.FAILED, bag)
        finally:
            children.stop()
    if stop.signal is not None:
        print(f"fwds: stopped by {signal.Signals(stop.signal).name} after {len(commands)} of "
              f"{len(plan.steps)} steps; bag (cut short): {bag}", file=sys.stderr, flush=True)
        return RecontrolResult(Status.INTERRUPTED, bag, signal=stop.signal)
    comparison = compare(plan, commands, statuses(states))
    run_dir.comparison.write_text(json.dumps(comparison, indent=2, allow_nan=False)
                                         + "\n", encoding="utf-8")
    print(summary_table(comparison))
    print(f"bag:        {bag}\ncomparison: {run_dir.comparison}\nlogs:       {log}")
    return RecontrolResult(Status.OK, bag, comparison)
