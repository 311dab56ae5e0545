"""How to run a scenario over DDS: the options of ``fwds run`` and ``fwds base-station``, typed
and checked once, as ros2bag's ``PlayOptions`` are. The verbs build them; the orchestrator's
``run``, ``dry_run`` and ``base_station`` read them and nothing else."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

from fwds_bringup.launch.hosts import HEARTBEAT_PERIOD, Discovery, PacketFaults
from fwds_bringup.launch.layout import Layout, fastest
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine
from fwds_kinematics.errors import ConfigError
from fwds_sim.wire.contract import RunMode
from fwds_sim.wire.qos import DEFAULT_REALTIME, RealtimeQos

__all__ = ["HostOptions", "LiveOptions", "RunOptions", "base_station_command"]


@dataclass(frozen=True)
class HostOptions:
    """``--hosts per-robot``: each robot on a network host of its own, its participants
    finding each other as ``discovery`` says, with packet ``faults`` on the robots' links and
    reliable writers heartbeating every ``heartbeat`` s."""

    discovery: Discovery = Discovery.SIMPLE
    faults: PacketFaults = field(default_factory=PacketFaults)
    heartbeat: float = HEARTBEAT_PERIOD


LOOPBACK = "127.0.0.1"


@dataclass(frozen=True)
class LiveOptions:
    """``--live``: the run served to Foxglove over WebSocket on ``host:port`` as it is
    recorded (port 0: a free one)."""

    host: str = LOOPBACK
    port: int = 8765


@dataclass(frozen=True)
class RunOptions:
    """One run over DDS: into ``out`` (``overwrite``: replacing a run there), in ``mode``, in
    ROS domain ``domain_id`` (None: a free one), the figures drawn or not; a realtime run's
    data topics written and read as ``realtime`` says; on one host, or on ``hosts``; which
    nodes share a process (``layout``, one host only; None: the fastest measured); the cars'
    and controllers' step functions (``engine``); served live to Foxglove (``live``)."""

    out: Path
    mode: RunMode = RunMode.LOCKSTEP
    domain_id: int | None = None
    overwrite: bool = False
    figures: bool = True
    realtime: RealtimeQos = DEFAULT_REALTIME
    hosts: HostOptions | None = None
    layout: Layout | Path | None = None
    engine: Engine = DEFAULT_ENGINE
    live: LiveOptions | None = None

    def __post_init__(self) -> None:
        if self.hosts is not None and self.layout not in (None, Layout.PER_NODE):
            raise ConfigError("--layout", "--layout", "auto or per-node with --hosts per-robot "
                              "(a process is on one host)", _layout_name(self.layout))
        if self.hosts is not None and self.live is not None and self.live.host != LOOPBACK:
            raise ConfigError("--live-host", "--live-host", f"{LOOPBACK} with --hosts "
                              "per-robot (nothing of the run leaves its own network)",
                              self.live.host)

    def layout_for(self, followers: int) -> Layout | Path:
        """The layout of a run of ``followers`` followers: the one given, else per-node across
        hosts, else the fastest measured for the mode and that many followers."""
        if self.layout is not None:
            return self.layout
        return Layout.PER_NODE if self.hosts is not None else fastest(self.mode, followers)


def _layout_name(layout: Layout | Path | None) -> str:
    return layout.value if isinstance(layout, Layout) else str(layout)


def base_station_command(options: RunOptions, scenario_file: Path, out: Path,
                         network: tuple[Path, str] | None = None) -> list[str]:
    """The ``fwds base-station`` command line of ``options``' run (its scenario in
    ``scenario_file``, its recording into ``out``): what a dry run tells to run on the base
    station; ``network``: the station's Fast DDS profile and the robots' network (CIDR),
    across hosts."""
    command = [sys.executable, "-m", "fwds_bringup.cli", "base-station", str(scenario_file),
               "--out", str(out), "--mode", options.mode.value]
    if options.domain_id is not None:
        command += ["--domain-id", str(options.domain_id)]
    if options.mode is RunMode.REALTIME:
        command += ["--realtime-inputs", options.realtime.reading.value,
                    "--history-depth", str(options.realtime.depth)]
    if network is not None:
        command += ["--profile", str(network[0]), "--network", network[1]]
    return command
