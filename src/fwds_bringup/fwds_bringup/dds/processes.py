"""The run's OS processes: start, watch, stop (the imperative shell of ``fwds run``).

Each child runs ``python -m <module> --ros-args --params-file <file> -r __node:=<name>`` with
stdout and stderr in ``logs/<name>.log``, or, hosting several nodes (``--layout``), the
container (:func:`container_command`) with its output in ``logs/<process>.log``. Children
get their own session, so a Ctrl-C on the terminal reaches only the orchestrator, which then
stops them in order; and they are told to terminate if the orchestrator dies
(``PR_SET_PDEATHSIG``), so none outlives a killed run.
"""

from __future__ import annotations

import ctypes
import signal
import subprocess
import sys
import time
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from fwds_bringup.dds.errors import ChildExitedError
from fwds_bringup.dds.shm import remove_leftovers

LOG_TAIL_LINES = 15
"""How many of a failed child's last log lines its error shows."""

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_LIBC = ctypes.CDLL(None, use_errno=True)
_PRCTL = _LIBC.prctl  # looked up here, not in the forked child


@dataclass(frozen=True)
class ChildSpec:
    """A child process: its name (the node's, or the process's when it hosts several), command
    line and log file, and the nodes it hosts (empty: the one named ``name``)."""

    name: str
    argv: tuple[str, ...]
    log: Path
    nodes: tuple[str, ...] = ()


def node_command(module: str, node: str, params_file: Path,
                 python: str = sys.executable) -> tuple[str, ...]:
    """The command line that runs node ``node`` of ``module`` with its params file."""
    return (python, "-m", module, "--ros-args", "--params-file", str(params_file),
            "-r", f"__node:={node}")


def container_command(nodes: Sequence[tuple[str, str, Path]],
                      python: str = sys.executable) -> tuple[str, ...]:
    """The command line of one process hosting ``nodes`` (module, node, params file each)."""
    return (python, "-m", "fwds_bringup.dds.container",
            *(f"{module}:{node}" for module, node, _ in nodes), "--ros-args",
            *(arg for _, _, params in nodes for arg in ("--params-file", str(params))))


def log_tail(path: Path, lines: int = LOG_TAIL_LINES) -> str:
    """The last ``lines`` lines of ``path`` (empty if it cannot be read)."""
    try:
        with path.open(encoding="utf-8", errors="replace") as log:
            return "".join(deque(log, maxlen=lines)).rstrip()
    except OSError:
        return ""


def _die_with_parent() -> None:
    # Runs in the child between fork and exec: only the pre-resolved libc call, no Python
    # machinery that could take a lock held by another thread at fork time.
    _PRCTL(_PR_SET_PDEATHSIG, signal.SIGTERM)


class Children:
    """The running children of one run, in start order, in ROS domain ``domain_id``."""

    def __init__(self, domain_id: int | None = None) -> None:
        self._running: list[tuple[ChildSpec, subprocess.Popen[bytes]]] = []
        self._domain_id = domain_id
        self._since = time.time()

    @property
    def pids(self) -> dict[str, int]:
        """Each child's process id, by name."""
        return {spec.name: process.pid for spec, process in self._running}

    def start(self, spec: ChildSpec, env: Mapping[str, str]) -> None:
        """Start ``spec`` with environment ``env`` (exactly: nothing else is inherited)."""
        spec.log.parent.mkdir(parents=True, exist_ok=True)
        with spec.log.open("wb") as log:
            process = subprocess.Popen(
                spec.argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                env=dict(env), start_new_session=True, preexec_fn=_die_with_parent)
        self._running.append((spec, process))

    def check(self) -> None:
        """Raise :class:`ChildExitedError` for the first child that has exited."""
        for spec, process in self._running:
            code = process.poll()
            if code is not None:
                raise ChildExitedError(spec.name, code, spec.log, log_tail(spec.log),
                                       spec.nodes)

    def stop(self, interrupt_wait: float = 5.0, terminate_wait: float = 2.0) -> dict[str, int]:
        """Stop every child: SIGINT (a node's clean shutdown), then SIGTERM after
        ``interrupt_wait`` s, then SIGKILL after ``terminate_wait`` s more. Returns each
        child's exit code (negative: the signal that ended it). Then removes the shared-memory
        files of Fast DDS that dead processes left (a child killed leaves its own:
        :mod:`fwds_bringup.dds.shm`)."""
        for sig, wait in ((signal.SIGINT, interrupt_wait), (signal.SIGTERM, terminate_wait),
                          (signal.SIGKILL, 5.0)):
            alive = [p for _, p in self._running if p.poll() is None]
            for process in alive:
                process.send_signal(sig)
            _wait_all(alive, wait)
        remove_leftovers(domain_id=self._domain_id, since=self._since)
        return {spec.name: process.returncode for spec, process in self._running}


def _wait_all(processes: Sequence[subprocess.Popen[bytes]], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    for process in processes:
        try:
            process.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            return
