"""docs/performance.md, a section per benchmark, each written by the benchmark that measures it.

A benchmark calls :func:`publish` with its section's name, the command that reproduces it and
its markdown (tables, with a sentence of what they show); the section is replaced between its
markers, the machine and the date once at its top, and the rest of the page is left as it is.
A section not measured yet says so. ``--no-publish`` on a benchmark prints without writing.
"""

from __future__ import annotations

import datetime
import os
import platform
import re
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


def _section(name: str, body: str) -> str:
    title, command = SECTIONS[name]
    begin, end = _markers(name)
    return f"{begin}\n## {title}\n\n`{command}`\n\n{body.strip()}\n{end}"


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
    if pattern.search(page):
        page = pattern.sub(lambda _: _section(name, dated), page)
    else:
        page = page.rstrip("\n") + f"\n\n{_section(name, dated)}\n"
    PAGE.write_text(page, encoding="utf-8")
    print(f"wrote the {SECTIONS[name][0]!r} section of {PAGE}")


def table(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)
