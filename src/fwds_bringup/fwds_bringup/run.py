"""``fwds run``: a scenario over DDS, one OS process per node, recorded, then analysed.

DIR gets ``params/<node>.yaml`` (each node's ROS params file), ``logs/<node>.log`` (each
node's output), ``bag/`` (the recording), ``metrics.json`` and the Figure 4 PNGs; realtime
runs add command latency to the metrics. Order: the environment is checked (DDS confined to
loopback, a domain of the run's own) before anything starts DDS; the children start before
the orchestrator's own DDS participant (no threads yet when they fork); the bag is closed
before the children are stopped, on every way out.
"""

from __future__ import annotations

import enum
import os
import shutil
import signal
import sys
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType

from fwds_bringup import outputs
from fwds_bringup.dds_env import check_confined, child_environment, free_domain
from fwds_bringup.node_params import (
    NodeSpec,
    RunMode,
    node_specs,
    publisher_counts,
    robot_names,
    subscription_counts,
    topics,
    write_params,
)
from fwds_bringup.outputs import RunSummary
from fwds_bringup.processes import ChildExitedError, Children, ChildSpec, node_command
from fwds_bringup.recorder import (
    Recording,
    RecordPlan,
    RunFailedError,
    StopRequest,
    record,
)
from fwds_bringup.run_data import RUN_SCENARIO_FILE
from fwds_bringup.scenario import Scenario
from fwds_kinematics.contract import CLOCK_TOPIC

# The variables that decide where this process's own DDS participant talks.
_DDS_VARIABLES = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                  "FASTRTPS_DEFAULT_PROFILES_FILE")


class Status(enum.Enum):
    """How a run ended."""

    OK = "ok"
    DIVERGED = "diverged"
    """It ran to the end, and a follower diverged."""
    FAILED = "failed"
    """A node died, the gate did not open, the run stalled or lost data."""
    INTERRUPTED = "interrupted"
    """SIGINT or SIGTERM stopped it; the bag holds what was recorded until then."""


@dataclass(frozen=True)
class RunResult:
    """A run's end: its status, the recording (unless it failed), the stopping signal if any,
    and its outputs' summary (if it ran to the end)."""

    status: Status
    bag: Path
    recording: Recording | None = None
    signal: int | None = None
    summary: RunSummary | None = None


def record_plan(scenario: Scenario, mode: RunMode, nodes: Sequence[NodeSpec]) -> RecordPlan:
    """What the recorder expects from ``nodes`` running ``scenario`` in ``mode``."""
    timing = scenario.timing
    return RecordPlan(mode=mode, topics=topics(scenario), nodes=tuple(n.name for n in nodes),
                      publishers=publisher_counts(scenario, mode),
                      clock_subscribers=subscription_counts(scenario, mode).get(CLOCK_TOPIC, 0),
                      robots=robot_names(scenario), dt=timing.dt, steps=timing.steps,
                      duration=timing.steps * timing.dt, scenario_name=scenario.name,
                      scenario_text=scenario.text)


@contextmanager
def stop_on_signals(stop: StopRequest) -> Iterator[None]:
    """Turn SIGINT and SIGTERM into a stop request (restoring the old handlers after)."""
    def request(signum: int, _: FrameType | None) -> None:
        stop.signal = signum

    previous = {sig: signal.signal(sig, request) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def node_child(spec: NodeSpec, out: Path) -> ChildSpec:
    """``spec`` as a child process of a run in ``out``: its params file written to
    ``out/params``, its output to ``out/logs/<node>.log``."""
    return ChildSpec(spec.name, node_command(spec.module, spec.name,
                                             write_params(spec, out / "params")),
                     out / "logs" / f"{spec.name}.log")


@contextmanager
def confined(env: Mapping[str, str]) -> Iterator[None]:
    """This process's own DDS settings from ``env`` (restored after)."""
    previous = {name: os.environ.get(name) for name in _DDS_VARIABLES}
    os.environ.update({name: env[name] for name in _DDS_VARIABLES})
    try:
        check_confined(os.environ)
        yield
    finally:
        for name, value in previous.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def prepare_run_directory(out: Path, overwrite: bool, domain_id: int | None, participants: int,
                          result_file: str) -> tuple[int, dict[str, str]]:
    """Make ``out`` ready for a run of ``participants`` DDS participants: the domain (a free one
    unless given) and the children's environment, checked confined to loopback first."""
    domain = domain_id if domain_id is not None else free_domain(participants=participants)
    env = child_environment(os.environ, domain)
    check_confined(env)
    outputs.prepare(out, overwrite)
    # Past prepare(), anything an earlier run left here may go: it must not pass for this one's.
    (out / result_file).unlink(missing_ok=True)
    for folder in ("params", "logs"):
        shutil.rmtree(out / folder, ignore_errors=True)
    return domain, env


def run(scenario: Scenario, out: Path, mode: RunMode = RunMode.LOCKSTEP,
        domain_id: int | None = None, *, overwrite: bool = False,
        nodes: Sequence[NodeSpec] | None = None) -> RunResult:
    """Run ``scenario`` over DDS into ``out``. ``domain_id``: the ROS domain (default: a free
    one); ``nodes``: what to start (default :func:`node_specs`; given, e.g. to try other
    parameters). Raises :class:`ConfigError` for bad input, before anything starts."""
    specs = tuple(nodes) if nodes is not None else node_specs(scenario, mode)
    domain, env = prepare_run_directory(out, overwrite, domain_id, len(specs) + 1,
                                        "metrics.json")
    # The bag gets the scenario only when it closes; a run killed before then keeps it here.
    (out / RUN_SCENARIO_FILE).write_text(scenario.text, encoding="utf-8")
    children = [node_child(spec, out) for spec in specs]
    plan = record_plan(scenario, mode, specs)
    bag = out / "bag"
    stop = StopRequest()
    print(f"fwds run: {scenario.name}, {mode.value}, {len(specs)} nodes, ROS_DOMAIN_ID={domain}",
          flush=True)
    with stop_on_signals(stop), confined(env):
        running = Children()
        try:
            for child in children:
                running.start(child, env)
            recording = record(plan, bag, domain, running.check, stop)
        except (ChildExitedError, RunFailedError) as error:
            print(f"fwds: failed: {error}\nbag (cut short): {bag}\nlogs: {out / 'logs'}",
                  file=sys.stderr, flush=True)
            return RunResult(Status.FAILED, bag)
        finally:
            running.stop()
    if recording.interrupted_by is not None:
        print(f"fwds: stopped by {signal.Signals(recording.interrupted_by).name} at "
              f"t = {recording.sim_time:.2f} s; bag (cut short, {recording.messages} "
              f"messages): {bag}", file=sys.stderr, flush=True)
        return RunResult(Status.INTERRUPTED, bag, recording, recording.interrupted_by)
    steps = f" ({scenario.timing.steps / recording.run_seconds:,.0f} steps/s)" if (
        mode is RunMode.LOCKSTEP) else ""
    print(f"fwds run: {recording.sim_time:.2f} s of run time in {recording.run_seconds:.2f} s"
          f"{steps}", flush=True)
    summary = _analyse(scenario, mode, recording, out)
    print(summary.table())
    print(f"bag:     {bag} ({recording.messages} messages)\nmetrics: {summary.metrics_file}")
    print("figures: " + ", ".join(str(p) for p in summary.figures))
    print(f"params:  {out / 'params'}\nlogs:    {out / 'logs'}")
    return RunResult(Status.DIVERGED if summary.any_diverged else Status.OK, bag, recording,
                     summary=summary)


def _analyse(scenario: Scenario, mode: RunMode, recording: Recording, out: Path) -> RunSummary:
    summary = outputs.analyse(recording.bag, out, scenario.convergence_threshold)
    lat = summary.metrics.get("latency")
    if mode is RunMode.REALTIME and isinstance(lat, dict):
        print(f"command latency: p50 {_ms(lat['p50_ms'])}, p99 {_ms(lat['p99_ms'])} over "
              f"{lat['samples']} commands; {summary.metrics['missed_deadlines']} later than "
              f"{lat['deadline_ms']:.1f} ms")
    return summary


def _ms(value: object) -> str:
    return "-" if value is None else f"{value:.2f} ms"
