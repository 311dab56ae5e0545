"""CPU time per process of a run: this process (the recorder) and each child, by node name.

A child's CPU is sampled from ``/proc/<pid>/stat`` every :data:`SAMPLE_PERIOD` while the
measured call runs; what it spends after its last sample is missed, and it is idle then (its
run over, waiting to be stopped). Comparing a long run with a short one of the same scenario
cancels start-up and teardown: :func:`per_step`.
"""

from __future__ import annotations

import os
import resource
import threading
from collections.abc import Callable, Iterator
from typing import TypeVar

SAMPLE_PERIOD = 0.1
"""How often (s) the children's CPU is read."""
RECORDER = "fwds_recorder"
"""The name this process's CPU is reported under."""
_TICKS = os.sysconf("SC_CLK_TCK")
_PAGE = os.sysconf("SC_PAGE_SIZE")

T = TypeVar("T")


def _node_name(argv: list[str]) -> str | None:
    """The node a child runs: ``-r __node:=NAME`` (a node) or ``--node NAME`` (a stand-in)."""
    for previous, arg in zip(["", *argv], argv, strict=False):
        if arg.startswith("__node:="):
            return arg.removeprefix("__node:=")
        if previous == "--node":
            return arg
    return None


def _children(parent: int) -> Iterator[tuple[str, list[str]]]:
    """Each of ``parent``'s children now: its pid and its ``/proc/<pid>/stat`` fields after
    the command name (``fields[1]`` is the parent)."""
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as stat:
                fields = stat.read().rsplit(")", 1)[1].split()
            if int(fields[1]) == parent:
                yield entry, fields
        except (OSError, IndexError, ValueError):
            continue  # gone meanwhile


def _cpu(fields: list[str]) -> float:
    return (int(fields[11]) + int(fields[12])) / _TICKS  # utime + stime


def _children_cpu(parent: int) -> dict[str, float]:
    """CPU seconds so far of ``parent``'s children that run a node, by node name."""
    found = {}
    for pid, fields in _children(parent):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
                argv = [a.decode() for a in cmdline.read().split(b"\0") if a]
        except OSError:
            continue  # gone meanwhile
        name = _node_name(argv)
        if name is not None:
            found[name] = _cpu(fields)
    return found


def _children_usage(parent: int) -> tuple[float, int]:
    """CPU seconds so far and resident bytes now of all of ``parent``'s children."""
    usages = [(_cpu(fields), int(fields[21]) * _PAGE) for _, fields in _children(parent)]
    return sum(c for c, _ in usages), sum(r for _, r in usages)


def _own_resident() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * _PAGE


def usage(call: Callable[[], T]) -> tuple[T, float, int]:
    """``call()``'s result, the CPU seconds this process and its children spent meanwhile,
    and the most resident memory (bytes) they held together at one sample."""
    cpu = {0: 0.0}
    peak = [0]
    done = threading.Event()
    me = os.getpid()

    def sample() -> None:
        while not done.wait(SAMPLE_PERIOD):
            children_cpu, resident = _children_usage(me)
            cpu[0] = max(cpu[0], children_cpu)  # a child that ended takes its CPU with it
            peak[0] = max(peak[0], resident + _own_resident())

    sampler = threading.Thread(target=sample, daemon=True)
    before = _own_cpu()
    sampler.start()
    try:
        result = call()
    finally:
        done.set()
        sampler.join()
    return result, cpu[0] + _own_cpu() - before, peak[0]


def _own_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def measured(call: Callable[[], T]) -> tuple[T, dict[str, float]]:
    """``call()``'s result and the CPU seconds each process spent meanwhile, by node name."""
    seen: dict[str, float] = {}
    done = threading.Event()

    def sample() -> None:
        while not done.wait(SAMPLE_PERIOD):
            seen.update(_children_cpu(os.getpid()))

    sampler = threading.Thread(target=sample, daemon=True)
    before = _own_cpu()
    sampler.start()
    try:
        result = call()
    finally:
        done.set()
        sampler.join()
    seen[RECORDER] = _own_cpu() - before
    return result, seen


def per_step(long: dict[str, float], short: dict[str, float], steps: int) -> dict[str, float]:
    """µs of CPU per step of each process: the long run's minus the short run's CPU, over
    ``steps``, the difference of their step counts."""
    return {name: (seconds - short.get(name, 0.0)) / steps * 1e6
            for name, seconds in long.items()}
