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
the override in its metadata), ``comparison.json`` (:func:`~fwds_bringup.analysis.recontrol.
compare`), ``params/`` and ``logs/``.

The plan and the comparison are pure and need no DDS (:mod:`fwds_bringup.analysis.recontrol`);
this module is the shell.
"""

from __future__ import annotations

import functools
import json
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from fwds_bringup.analysis.recontrol import (
    OPEN_LOOP,
    RECONTROL_NODE,
    Comparison,
    Plan,
    Step,
    compare,
    statuses,
    summary_table,
)
from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.bag.keys import SCENARIO_KEY, SCENARIO_NAME_KEY
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.dds.bag_recorder import SLICE, BagRecorder
from fwds_bringup.dds.errors import ChildExitedError, RecontrolFailedError
from fwds_bringup.dds.orchestrator import Status, node_child
from fwds_bringup.dds.processes import Children, log_tail
from fwds_bringup.dds.recorder import GATE_TIMEOUT
from fwds_bringup.dds.session import StopRequest, confined, prepare_run_directory, stop_on_signals
from fwds_bringup.launch.graph import Topic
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
    cmd_drive_topic,
    controller_state_topic,
    joint_states_topic,
    odom_topic,
)
from fwds_sim.wire.qos import QosKind
from fwds_sim.wire.time import NS_PER_S, first_stamp_ns

SOURCE_KEY = "fwds.recontrol.source"
"""``custom_data`` key of the new bag: the path of the bag its inputs came from."""
STEP_TIMEOUT = 10.0
"""Wall time (s) the controller has to answer one step before the run fails."""


# --- the shell: one controller process, driven over DDS ---------------------------------------


@dataclass(frozen=True)
class RecontrolResult:
    """How a recontrol run ended (``Status.OK``, ``FAILED`` or ``INTERRUPTED``), the new bag,
    the comparison (when it ran to the end) and the stopping signal (if one did)."""

    status: Status
    bag: Path
    comparison: Comparison | None = None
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
