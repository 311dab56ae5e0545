"""Discovery across hosts: how long ``fwds run --hosts per-robot`` takes from its start to the
start gate opening (every node ready, every endpoint matched), for 3, 6 and 11 robots, with
simple discovery (unicast to every host) and with a discovery server.

Each robot count is the default scenario with followers added in a column behind the leader;
each run is a lockstep run of 0.5 s in a process of its own, timed by the line ``fwds run``
prints when the gate opens. Needs root (network namespaces). Writes the "hosts" section of
docs/performance.md (:mod:`performance_page`), with the discovery server's time against simple
discovery's, unless ``--no-publish`` (then prints it).

    ./fwds-env python benchmarks/bench_hosts.py [--robots 3,6,11] [--repeats 3] [--no-publish]
"""

from __future__ import annotations

import argparse
import math
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml
from performance_page import publish_or_print, table

from fwds_bringup.scenario.shipped import resolve

READY = re.compile(r"all (\d+) nodes ready after ([0-9.]+) s")
DISCOVERIES = ("simple", "server")

Times = tuple[float, float, float]
"""Median, least and most (s)."""


def scenario(robots: int, folder: Path) -> Path:
    """The default scenario with ``robots - 1`` followers, 0.5 s long."""
    document = yaml.safe_load(resolve("default").read_text())
    leader = document["robots"]["leader"]
    document["robots"] = {"leader": leader}
    for i in range(1, robots):
        row, side = divmod(i - 1, 2)
        bearing = -45.0 if side == 0 else 45.0
        distance = 1.9 * (row + 1)
        theta = math.radians(30.0 + bearing)
        document["robots"][f"follower{i}"] = {
            "follows": "leader", "slot": {"distance": distance, "bearing_deg": bearing},
            "initial": {"x": round(2.0 - distance * math.cos(theta), 3),
                        "y": round(1.0 - distance * math.sin(theta), 3),
                        "theta_deg": 30.0, "phi_deg": 0.0}}
    document["timing"]["duration"] = 0.5
    path = folder / f"robots_{robots}.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    return path


def gate_seconds(path: Path, discovery: str, out: Path) -> float:
    """One run's time to the start gate (s)."""
    done = subprocess.run(
        [sys.executable, "-m", "fwds_bringup.cli", "run", str(path), "--out", str(out),
         "--overwrite", "--no-figures", "--hosts", "per-robot", "--discovery", discovery],
        capture_output=True, text=True, check=False, timeout=300)
    found = READY.search(done.stdout)
    if done.returncode != 0 or found is None:
        msg = f"run failed ({done.returncode}):\n{done.stdout}\n{done.stderr}"
        raise RuntimeError(msg)
    return float(found.group(2))


def body(results: dict[int, dict[str, Times]], repeats: int) -> str:
    """The section of docs/performance.md: the table as printed, with the discovery server's
    median over simple discovery's, and what it shows."""
    rows = []
    ratios = []
    for robots, medians in results.items():
        simple, server = (medians[d][0] for d in DISCOVERIES)
        ratios.append(server / simple)
        rows.append([str(robots), str(2 * robots),
                     *(f"{m:.1f} ({lo:.1f}-{hi:.1f})" for m, lo, hi in medians.values()),
                     f"{server / simple:.2f}"])
    lo, hi = min(ratios), max(ratios)
    span = f"{lo:.2f}" if f"{lo:.2f}" == f"{hi:.2f}" else f"{lo:.2f}-{hi:.2f}"
    return "\n\n".join([
        "From the start of `fwds run --hosts per-robot` (a network host per robot) to every "
        "node ready and every endpoint matched, when the start gate opens: lockstep runs of "
        "0.5 s, the default scenario with followers added behind the leader, "
        + (f"median of {repeats} runs and range" if repeats > 1 else "one run")
        + ", with simple discovery (unicast to every host) and with a discovery server.",
        table(["robots", "nodes", "simple discovery (s)", "discovery server (s)",
               "server / simple"], rows),
        f"With the discovery server the gate opened in {span} times the time simple "
        "discovery took"
        + (f", from {min(results)} to {max(results)} robots." if len(results) > 1 else "."),
    ])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="3,6,11")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section, do not write docs/performance.md")
    args = parser.parse_args()
    print("| robots | nodes | simple discovery (s) | discovery server (s) |")
    print("|---|---|---|---|")
    results: dict[int, dict[str, Times]] = {}
    with tempfile.TemporaryDirectory() as folder:
        for robots in (int(n) for n in args.robots.split(",")):
            path = scenario(robots, Path(folder))
            medians: dict[str, Times] = {}
            for discovery in DISCOVERIES:
                times = [gate_seconds(path, discovery, Path(folder) / "run")
                         for _ in range(args.repeats)]
                medians[discovery] = (statistics.median(times), min(times), max(times))
            results[robots] = medians
            nodes = 2 * robots
            cells = [f"{m:.1f} ({lo:.1f}-{hi:.1f})" for m, lo, hi in medians.values()]
            print(f"| {robots} | {nodes} | {cells[0]} | {cells[1]} |", flush=True)
    text = body(results, args.repeats)
    publish_or_print("hosts", text, args.no_publish)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
