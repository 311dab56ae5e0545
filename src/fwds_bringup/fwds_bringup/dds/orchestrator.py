"""``fwds run``: a scenario over DDS, one OS process per node, recorded, then analysed.

DIR gets ``params/<node>.yaml`` (each node's ROS params file), ``logs/<node>.log`` (each
node's output), ``bag/`` (the recording), ``metrics.json`` and the Figure 4 PNGs; realtime
runs add command latency to the metrics. Order: the environment is checked (DDS confined to
loopback, a domain of the run's own) before anything starts DDS; the children start before
the orchestrator's own DDS participant (no threads yet when they fork); the bag is closed
before the children are stopped, on every way out.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import functools
import shutil
import signal
import sys
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from fwds_bringup.analysis import pipeline as outputs
from fwds_bringup.analysis.pipeline import RunSummary
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.dds.env import (
    PROFILE_VARIABLE,
    check_confined,
    check_host_confined,
    host_environment,
)
from fwds_bringup.dds.errors import ChildExitedError, RunFailedError
from fwds_bringup.dds.hosts import Outages, entered, in_namespace, made, require_root
from fwds_bringup.dds.live_parameters import NodeParameters
from fwds_bringup.dds.processes import Children, ChildSpec, container_command, node_command
from fwds_bringup.dds.recorder import Recording, RecordPlan, record
from fwds_bringup.dds.session import StopRequest, confined, prepare_run_directory, stop_on_signals
from fwds_bringup.launch.graph import (
    RECORDER,
    NodeSpec,
    command_linked,
    linked,
    publisher_counts,
    publisher_nodes,
    robot_names,
    sources,
    subscription_counts,
    topics,
)
from fwds_bringup.launch.hosts import (
    SERVER_NODE,
    Discovery,
    Host,
    HostPlan,
    PacketFaults,
    host_plan,
    host_profile,
    run_id,
)
from fwds_bringup.launch.layout import Layout, Process, processes, read_layout
from fwds_bringup.launch.options import (
    HostOptions,
    LiveOptions,
    RunOptions,
    base_station_command,
)
from fwds_bringup.launch.params import node_specs, write_params
from fwds_bringup.live.server import LiveServer
from fwds_bringup.scenario.scenario import Scenario
from fwds_sim.wire.contract import CLOCK_TOPIC, RunMode, is_posture_broadcast
from fwds_sim.wire.qos import DEFAULT_REALTIME, QosKind, RealtimeQos


class Status(enum.Enum):
    """How a run ended."""

    OK = "ok"
    DIVERGED = "diverged"
    """It ran to the end, and a follower diverged."""
    CONTACT = "contact"
    """It ran to the end, and robots touched, or one touched an obstacle."""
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


def record_plan(scenario: Scenario, mode: RunMode, nodes: Sequence[NodeSpec],
                realtime: RealtimeQos = DEFAULT_REALTIME) -> RecordPlan:
    """What the recorder expects from ``nodes`` running ``scenario`` in ``mode``; in realtime
    it reads the data topics as reliably as the nodes do (``realtime.reading``)."""
    timing = scenario.timing
    kind = realtime.reading.kind if mode is RunMode.REALTIME else QosKind.DATA
    read = tuple(dataclasses.replace(t, qos=kind) if t.qos is QosKind.DATA else t
                 for t in topics(scenario))
    # Lockstep's clock and end read the commands and the links' copies: only those must be
    # the trusted publishers' (realtime reads none of them; the posture and clock, neither).
    guarded = {} if mode is RunMode.REALTIME else {
        topic: nodes for topic, nodes in sources(scenario, mode).items()
        if not is_posture_broadcast(topic) and topic != CLOCK_TOPIC}
    return RecordPlan(mode=mode, topics=read, nodes=tuple(n.name for n in nodes),
                      publishers=publisher_counts(scenario, mode),
                      clock_subscribers=subscription_counts(scenario, mode).get(CLOCK_TOPIC, 0),
                      robots=robot_names(scenario), dt=timing.dt, steps=timing.steps,
                      duration=timing.steps * timing.dt, scenario_name=scenario.name,
                      scenario_text=scenario.text, links=linked(scenario),
                      command_links=command_linked(scenario),
                      publisher_nodes=publisher_nodes(scenario, mode),
                      sources=guarded)


def node_child(spec: NodeSpec, run_dir: RunDirectory, namespace: str | None = None
               ) -> ChildSpec:
    """``spec`` as a child process of a run in ``run_dir``: its params file written there, its
    output to its log; inside the network ``namespace`` of its host, if given."""
    argv = node_command(spec.module, spec.name, write_params(spec, run_dir.params))
    return ChildSpec(spec.name, argv if namespace is None else in_namespace(namespace, argv),
                     run_dir.log(spec.name))


def process_child(process: Process, run_dir: RunDirectory) -> ChildSpec:
    """``process`` as a child of a run in ``run_dir``: a node's own process
    (:func:`node_child`), or one hosting several (its output in the process's log)."""
    if len(process.nodes) == 1:
        return node_child(process.nodes[0], run_dir)
    argv = container_command([(spec.module, spec.name, write_params(spec, run_dir.params))
                              for spec in process.nodes])
    return ChildSpec(process.name, argv, run_dir.log(process.name),
                     tuple(spec.name for spec in process.nodes))


@dataclass(frozen=True)
class _Hosts:
    """A host run's hosts, each host's environment and the recorder's (profiles written to
    the run directory's ``hosts``), and the discovery server to start first, if the run has
    one."""

    plan: HostPlan
    env: dict[str, dict[str, str]]
    recorder_env: dict[str, str]
    server: ChildSpec | None
    discovery: Discovery
    faults: PacketFaults
    heartbeat: float

    @staticmethod
    def make(scenario: Scenario, specs: Sequence[NodeSpec], run_dir: RunDirectory,
             env: Mapping[str, str], options: HostOptions, *, root: bool = True) -> _Hosts:
        discovery, heartbeat = options.discovery, options.heartbeat
        if root:
            require_root()
        plan = host_plan(scenario, specs, run_id(run_dir.root))
        folder = run_dir.hosts
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)

        def environment(name: str, host: Host, role: str) -> dict[str, str]:
            profile = folder / f"{name}.xml"
            profile.write_text(host_profile(plan, host, discovery, role, heartbeat),
                               encoding="utf-8")
            checked = host_environment(env, profile)
            check_host_confined(checked, plan.addresses)
            return checked

        envs = {host.name: environment(host.name, host, "CLIENT") for host in plan.hosts}
        base = plan.host_of(RECORDER)
        # The recorder hears of every endpoint: a super client of the server.
        recorder = environment(RECORDER, base, "SUPER_CLIENT")
        server = None
        if discovery is Discovery.SERVER:
            profile = Path(environment(SERVER_NODE, base, "SERVER")[PROFILE_VARIABLE])
            binary = str(Path(sys.executable).parent / "fast-discovery-server")
            server = ChildSpec(SERVER_NODE, in_namespace(base.namespace, (binary, "-x",
                                                                          str(profile))),
                               run_dir.log(SERVER_NODE))
        return _Hosts(plan, envs, recorder, server, discovery, options.faults, heartbeat)

    def document(self) -> str:
        """The network, for the bag's metadata: hosts, discovery, packet faults."""
        return yaml.safe_dump({
            "hosts": {h.name: {"namespace": h.namespace, "address": h.address,
                               "nodes": list(h.nodes)} for h in self.plan.hosts},
            "discovery": self.discovery.value,
            "heartbeat_period_s": self.heartbeat,
            "faults": self.faults.as_data()}, sort_keys=False)

    def of(self, node: str) -> tuple[str, dict[str, str]]:
        """The namespace and environment of ``node``'s host."""
        host = self.plan.host_of(node)
        return host.namespace, self.env[host.name]

    def check(self, env: Mapping[str, str]) -> None:
        """The orchestrator's own environment: the base station's."""
        check_host_confined(env, self.plan.addresses)


def dry_run(scenario: Scenario, options: RunOptions) -> str:
    """What :func:`run` would start, where, with which environment, written into
    ``options.out`` (params files, host profiles) and told as text: the plan to follow by hand
    on real machines (docs/dds_stack.md, "Hosts"). Starts nothing; needs no root; the packet
    faults are the kernel's on this machine, not part of the plan."""
    run_dir, mode = RunDirectory(options.out), options.mode
    specs = node_specs(scenario, mode, options.realtime, options.engine)
    # The recorder, and with --live the node that reads and sets the nodes' parameters.
    domain, env = prepare_run_directory(run_dir, options.overwrite, options.domain_id,
                                        len(specs) + (2 if options.live else 1),
                                        run_dir.metrics)
    placed = (None if options.hosts is None else
              _Hosts.make(scenario, specs, run_dir, env, options.hosts, root=False))
    names = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", PROFILE_VARIABLE)
    where = "1 host" if placed is None else f"{len(placed.plan.hosts)} hosts"
    lines = [f"fwds run --dry-run: {scenario.name}, {mode.value}, {len(specs)} nodes, {where}"
             + ("" if placed is None else f", {placed.discovery.value} discovery")
             + f", ROS_DOMAIN_ID={domain}"]
    groups = ([("this machine", "loopback", env, [s.name for s in specs] + [RECORDER])]
              if placed is None else
              [(h.name, f"{h.address}/{placed.plan.prefix}", placed.env[h.name], list(h.nodes))
               for h in placed.plan.hosts])
    # The command each node runs with on its host (not in this machine's namespaces).
    commands = {spec.name: node_child(spec, run_dir).argv for spec in specs}
    recorder_env = env if placed is None else placed.recorder_env
    run_dir.scenario.write_text(scenario.text, encoding="utf-8")
    base = base_station_command(
        dataclasses.replace(options, domain_id=domain), run_dir.scenario, run_dir.base_station,
        None if placed is None else (Path(recorder_env[PROFILE_VARIABLE]),
                                     str(placed.plan.subnet)))
    for host, address, host_env, nodes in groups:
        lines.append(f"host {host} ({address}): {', '.join(nodes)}")
        lines.append("  env: " + " ".join(f"{n}={host_env[n]}" for n in names))
        if placed is not None and placed.server is not None and RECORDER in nodes:
            lines.append(f"  {SERVER_NODE}: {' '.join(placed.server.argv[4:])}")
        for node in nodes:
            if node == RECORDER:
                # Records, opens the start gate (in lockstep keeps /clock): `fwds base-station`.
                lines.append(f"  {RECORDER}: {' '.join(base)}")
            else:
                lines.append(f"  {node}: {' '.join(commands[node])}")
    return "\n".join(lines)


def run(scenario: Scenario, options: RunOptions,
        nodes: Sequence[NodeSpec] | None = None) -> RunResult:
    """Run ``scenario`` over DDS as ``options`` say; ``nodes``: what to start (default
    :func:`node_specs` of the options; given, e.g. to try other parameters). Call it so in a
    process that has not started DDS yet, as ``fwds run`` is (Fast DDS reads its profile once
    per process, and the recorder's is the base station's). Raises :class:`ConfigError` for
    bad input, before anything starts."""
    run_dir, mode, realtime = RunDirectory(options.out), options.mode, options.realtime
    specs = tuple(nodes) if nodes is not None else node_specs(scenario, mode, realtime,
                                                                 options.engine)
    layout = options.layout_for(len(scenario.formation.followers))
    placement = processes(specs, layout if isinstance(layout, Layout)
                          else read_layout(layout, specs))
    domain, env = prepare_run_directory(run_dir, options.overwrite, options.domain_id,
                                        len(specs) + 1, run_dir.metrics)
    run_dir.scenario.write_text(scenario.text, encoding="utf-8")
    placed = (None if options.hosts is None else
              _Hosts.make(scenario, specs, run_dir, env, options.hosts))
    children = ([(process_child(p, run_dir), env) for p in placement]
                if placed is None else
                [(node_child(spec, run_dir, placed.of(spec.name)[0]), placed.of(spec.name)[1])
                 for spec in specs])
    plan = record_plan(scenario, mode, specs, realtime)
    if placed is not None:
        plan = dataclasses.replace(plan, network=placed.document())
    bag = run_dir.bag
    stop = StopRequest()
    where = "" if placed is None else (f", {len(placed.plan.hosts)} hosts, "
                                       f"{placed.discovery.value} discovery")
    in_processes = "one process" if len(placement) == 1 else f"{len(placement)} processes"
    print(f"fwds run: {scenario.name}, {mode.value}, {len(specs)} nodes in {in_processes}"
          f"{where}, ROS_DOMAIN_ID={domain}", flush=True)
    own_env, check = (env, check_confined) if placed is None else (
        placed.recorder_env, placed.check)
    # The live server binds before any host's namespace is entered: in the user's.
    with (stop_on_signals(stop), _served(options.live, plan) as live,
          confined(own_env, check), _made(placed) as base):
        running = Children(domain)
        outages = None if placed is None else Outages(placed.plan, placed.faults)
        parameters = _parameters(live, plan, domain)

        def launch() -> None:
            for child, child_env in children:
                running.start(child, child_env)

        try:
            # Across hosts (a handful of nodes) everything starts before the recorder, as
            # the host tests measured it; on one host the recorder first.
            if placed is not None:
                if placed.server is not None:
                    running.start(placed.server, placed.recorder_env)
                launch()
            with base:
                recording = record(plan, bag, domain, running.check, stop,
                                   None if outages is None else outages.start,
                                   launch if placed is None else None, live)
        except (ChildExitedError, RunFailedError) as error:
            print(f"fwds: failed: {error}\nbag (cut short): {bag}\nlogs: {run_dir.logs}",
                  file=sys.stderr, flush=True)
            return RunResult(Status.FAILED, bag)
        finally:
            if outages is not None:
                outages.stop()
            if live is not None and parameters is not None:
                live.serve_parameters(None)
                parameters.close()
            running.stop()
    return _conclude(scenario, mode, recording, run_dir, options.figures)


@contextlib.contextmanager
def _served(live: LiveOptions | None, plan: RecordPlan) -> Iterator[LiveServer | None]:
    """The run's live server while it runs (``--live``), said; none without."""
    if live is None:
        yield None
        return
    server = LiveServer([(t.name, t.msgtype) for t in plan.topics], live.host, live.port,
                        clock=plan.mode is RunMode.LOCKSTEP)
    print(f"fwds run: live at {server.url} (Foxglove: Open connection, Foxglove WebSocket)",
          flush=True)
    try:
        yield server
    finally:
        server.close()


def _parameters(live: LiveServer | None, plan: RecordPlan, domain: int
                ) -> NodeParameters | None:
    """The run's nodes' parameters for the live server's clients (none without one)."""
    if live is None:
        return None
    parameters = NodeParameters([f"/{node}" for node in plan.nodes], domain)
    live.serve_parameters(parameters)
    return parameters


def base_station(scenario: Scenario, options: RunOptions,
                 network: tuple[Path, Collection[str]] | None = None) -> RunResult:
    """The base station's side of a run whose nodes were started elsewhere, each from its
    params file (docs/deploy.md): record ``scenario``'s topics into ``options.out``, open the
    start gate once every node of the run is ready (in lockstep, keep ``/clock``), analyse.
    Starts no node. ``network``: this station's Fast DDS profile and the addresses it may name
    (checked, as a host run's are); default: loopback."""
    run_dir, mode, realtime = RunDirectory(options.out), options.mode, options.realtime
    specs = node_specs(scenario, mode, realtime)
    domain, env = prepare_run_directory(run_dir, options.overwrite, options.domain_id,
                                        len(specs) + 1, run_dir.metrics)
    run_dir.scenario.write_text(scenario.text, encoding="utf-8")
    check: Callable[[Mapping[str, str]], None] = check_confined
    if network is not None:
        profile, addresses = network
        env = host_environment(env, profile)
        check = functools.partial(check_host_confined, addresses=addresses)
    plan = record_plan(scenario, mode, specs, realtime)
    bag = run_dir.bag
    stop = StopRequest()
    print(f"fwds base-station: {scenario.name}, {mode.value}, ROS_DOMAIN_ID={domain}; "
          f"waiting for {', '.join(plan.nodes)}", flush=True)
    with stop_on_signals(stop), confined(env, check):
        try:
            recording = record(plan, bag, domain, lambda: None, stop)
        except RunFailedError as error:
            print(f"fwds: failed: {error}\nbag (cut short): {bag}", file=sys.stderr,
                  flush=True)
            return RunResult(Status.FAILED, bag)
    return _conclude(scenario, mode, recording, run_dir, options.figures)


def _conclude(scenario: Scenario, mode: RunMode, recording: Recording, run_dir: RunDirectory,
              figures: bool) -> RunResult:
    """A recorded run's end: said, analysed (unless stopped by a signal), its result."""
    bag = recording.bag
    if recording.interrupted_by is not None:
        print(f"fwds: stopped by {signal.Signals(recording.interrupted_by).name} at "
              f"t = {recording.sim_time:.2f} s; bag (cut short, {recording.messages} "
              f"messages): {bag}", file=sys.stderr, flush=True)
        return RunResult(Status.INTERRUPTED, bag, recording, recording.interrupted_by)
    steps = f" ({scenario.timing.steps / recording.run_seconds:,.0f} steps/s)" if (
        mode is RunMode.LOCKSTEP) else ""
    print(f"fwds run: {recording.sim_time:.2f} s of run time in {recording.run_seconds:.2f} s"
          f"{steps}", flush=True)
    summary = _analyse(scenario, mode, recording, run_dir.root, figures)
    print(summary.table())
    for note in summary.notes():
        print(f"fwds: note: {note}", file=sys.stderr)
    print(f"bag:     {bag} ({recording.messages} messages)\nmetrics: {summary.metrics_file}")
    if summary.figures:
        print("figures: " + ", ".join(str(p) for p in summary.figures))
    for name, folder in (("params", run_dir.params), ("logs", run_dir.logs)):
        if folder.is_dir():  # a base station's run has neither: its nodes ran elsewhere
            print(f"{name + ':':8} {folder}")
    status = (Status.DIVERGED if summary.any_diverged else Status.CONTACT if summary.contacts
              else Status.OK)
    return RunResult(status, bag, recording,
                     summary=summary)


@contextlib.contextmanager
def _made(placed: _Hosts | None) -> Iterator[contextlib.AbstractContextManager[None]]:
    """The run's hosts made (removed on the way out), and how to enter the base station's;
    nothing to make or enter on one host."""
    if placed is None:
        yield contextlib.nullcontext()
        return
    with made(placed.plan, placed.faults):
        yield entered(placed.plan.host_of(RECORDER).namespace)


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
