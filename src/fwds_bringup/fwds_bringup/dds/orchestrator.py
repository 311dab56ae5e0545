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
import signal
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from fwds_bringup.analysis import pipeline as outputs
from fwds_bringup.analysis.pipeline import RunSummary
from fwds_bringup.analysis.run_data import RUN_SCENARIO_FILE
from fwds_bringup.dds.errors import ChildExitedError, RunFailedError
from fwds_bringup.dds.processes import Children, ChildSpec, node_command
from fwds_bringup.dds.recorder import Recording, RecordPlan, record
from fwds_bringup.dds.session import StopRequest, confined, prepare_run_directory, stop_on_signals
from fwds_bringup.launch.graph import (
    NodeSpec,
    command_linked,
    linked,
    publisher_counts,
    robot_names,
    subscription_counts,
    topics,
)
from fwds_bringup.launch.params import node_specs, write_params
from fwds_bringup.scenario.scenario import Scenario
from fwds_sim.wire.contract import CLOCK_TOPIC, RunMode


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
                      scenario_text=scenario.text, links=linked(scenario),
                      command_links=command_linked(scenario))


def node_child(spec: NodeSpec, out: Path) -> ChildSpec:
    """``spec`` as a child process of a run in ``out``: its params file written to
    ``out/params``, its output to ``out/logs/<node>.log``."""
    return ChildSpec(spec.name, node_command(spec.module, spec.name,
                                             write_params(spec, out / "params")),
                     out / "logs" / f"{spec.name}.log")


def run(scenario: Scenario, out: Path, mode: RunMode = RunMode.LOCKSTEP,
        domain_id: int | None = None, *, overwrite: bool = False,
        nodes: Sequence[NodeSpec] | None = None, figures: bool = True) -> RunResult:
    """Run ``scenario`` over DDS into ``out``. ``domain_id``: the ROS domain (default: a free
    one); ``nodes``: what to start (default :func:`node_specs`; given, e.g. to try other
    parameters); ``figures``: whether the analysis draws the PNGs. Raises
    :class:`ConfigError` for bad input, before anything starts."""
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
    summary = _analyse(scenario, mode, recording, out, figures)
    print(summary.table())
    print(f"bag:     {bag} ({recording.messages} messages)\nmetrics: {summary.metrics_file}")
    if summary.figures:
        print("figures: " + ", ".join(str(p) for p in summary.figures))
    print(f"params:  {out / 'params'}\nlogs:    {out / 'logs'}")
    return RunResult(Status.DIVERGED if summary.any_diverged else Status.OK, bag, recording,
                     summary=summary)


def _analyse(scenario: Scenario, mode: RunMode, recording: Recording, out: Path,
             figures: bool) -> RunSummary:
    summary = outputs.analyse(recording.bag, out, scenario.convergence_threshold,
                              figures=figures)
    lat = summary.metrics.get("latency")
    if mode is RunMode.REALTIME and isinstance(lat, dict):
        print(f"command latency: p50 {_ms(lat['p50_ms'])}, p99 {_ms(lat['p99_ms'])} over "
              f"{lat['samples']} commands; {summary.metrics['missed_deadlines']} later than "
              f"{lat['deadline_ms']:.1f} ms")
    return summary


def _ms(value: object) -> str:
    return "-" if value is None else f"{value:.2f} ms"
