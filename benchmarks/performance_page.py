"""docs/performance.md, a section per benchmark, each written by the benchmark that measures it.

A benchmark calls :func:`publish` with its section's name and its markdown (tables, with a
sentence of what they show); the section is replaced between its markers, under the command
that made it (the script's own command line) and the machine and the date, and the rest of the
page is left as it is.
A section not measured yet says so. ``--no-publish`` on a benchmark prints without writing.
"""

from __future__ import annotations

import datetime
import os
import platform
import re
import sys
from pathlib import Path

PAGE = Path(__file__).resolve().parents[1] / "docs" / "performance.md"

SECTIONS = {
    "batch": ("The batch simulator", "make bench"),
    "io": ("Bags, fwds sim and fwds report", "./fwds-env python benchmarks/bench_io.py"),
    "figures": ("The figures", "./fwds-env python benchmarks/bench_figures.py"),
    "daemon": ("Through the daemon", "./fwds-env python benchmarks/bench_daemon.py"),
    "dds": ("A run over DDS", "./fwds-env python benchmarks/bench_dds.py"),
    "scale": ("Scale: followers and layouts", "./fwds-env python benchmarks/bench_scale.py"),
    "realtime_floor": ("The realtime floor", "./fwds-env python benchmarks/realtime_floor.py"),
    "hosts": ("Discovery across hosts", "./fwds-env python benchmarks/bench_hosts.py"),
    "qos": ("QoS under loss", "./fwds-env python benchmarks/qos_study.py"),
    "safety": ("The safety filter", "./fwds-env python benchmarks/bench_safety.py"),
    "live": ("Served live to Foxglove", "./fwds-env python benchmarks/bench_live.py"),
    "sweep": ("Sweeps", "./fwds-env python benchmarks/bench_sweep.py"),
    "mpc": ("The model-predictive follower", "./fwds-env python benchmarks/bench_mpc.py"),
}
"""Each section's name, title and the command that writes it, in the page's order."""

HEADER = """# Performance

Every figure on this page was measured on this project's own commands by the benchmark its
section names, which wrote the section; the command under each title reproduces it. The
machine and the date are at the top of each section: figures from different sections may come
from different sittings, and a ratio measured within one run (each benchmark's baseline beside
its figure) is what to compare across machines.
"""


def machine() -> str:
    """This machine, as a section states it: CPU model, cores, Python, the OS."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"{platform.system()} {platform.release()}")


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- begin {name} -->", f"<!-- end {name} -->"


def _section(name: str, body: str, command: str | None = None) -> str:
    title, default = SECTIONS[name]
    begin, end = _markers(name)
    return f"{begin}\n## {title}\n\n`{command or default}`\n\n{body.strip()}\n{end}"


def _invocation() -> str | None:
    """The command this process was started with, as the page gives it (None if it is not a
    benchmark script of this folder)."""
    script = Path(sys.argv[0])
    if script.parent.resolve() != PAGE.parents[1] / "benchmarks":
        return None
    return " ".join(["./fwds-env python", f"benchmarks/{script.name}", *sys.argv[1:]])


def _page() -> str:
    """The page as it is, or a new one with every section still to measure."""
    if PAGE.is_file():
        return PAGE.read_text(encoding="utf-8")
    return HEADER + "".join(f"\n{_section(name, 'Not measured yet.')}\n" for name in SECTIONS)


def publish(name: str, body: str) -> None:
    """Replace section ``name``'s body with ``body`` (markdown), dated and with the machine."""
    if name not in SECTIONS:
        msg = f"no section {name!r} on {PAGE.name}; the sections are {', '.join(SECTIONS)}"
        raise ValueError(msg)
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    dated = f"Measured {stamp} on {machine()}.\n\n{body.strip()}"
    page = _page()
    begin, end = _markers(name)
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.DOTALL)
    section = _section(name, dated, _invocation())
    if pattern.search(page):
        page = pattern.sub(lambda _: section, page)
    else:
        page = page.rstrip("\n") + f"\n\n{section}\n"
    PAGE.write_text(page, encoding="utf-8")
    print(f"wrote the {SECTIONS[name][0]!r} section of {PAGE}")


def publish_or_print(name: str, body: str, no_publish: bool) -> None:
    """Section ``name``'s ``body`` onto the page (:func:`publish`), or printed instead
    (``--no-publish``)."""
    if no_publish:
        print(f"\n{body}")
    else:
        publish(name, body)


def table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)
