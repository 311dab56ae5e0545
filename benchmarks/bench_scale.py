"""How ``fwds run`` scales with the number of followers in each process layout (``--layout``).

- Lockstep steps/s for each follower count and layout (runs of one count alternate the
  layouts, repeated, so a drift in the machine's speed touches them alike; median and range),
  beside the protocol floor (:mod:`protocol_floor`: stand-ins carrying the same messages
  between one process per node, doing nothing else; measured in each round after its layouts,
  median and range) and the raw ping-pong round trip, all in the same invocation.
- Realtime capacity (cars 100 Hz, controllers 50 Hz): per follower count and layout, the
  command latency p50/p99/max, the commands later than one controller period, CPU (% of one
  core) and resident memory per robot, the total memory, the time from start to the start
  gate opening, and the states the recorder lost. N_max is the largest count with p99 under
  one controller period, nothing late and nothing lost. A layout's counts are measured upwards
  until one it does not carry: more followers only load the machine more.

The scenarios come from ``fwds scenario new`` (grid, 3 m apart, circle). Figures:
``scale_latency.png`` (p99 against N per layout) and ``scale_steps.png`` (lockstep steps/s
against N per layout). Writes the "scale" section of docs/performance.md
(:mod:`performance_page`), the figures embedded, unless ``--no-publish``: then it prints the
section and draws the figures into a temporary directory, keeping nothing.

    ./fwds-env python benchmarks/bench_scale.py [--steps 2000] [--repeats 3] [--seconds 60]
        [--no-publish]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from bench_dds import ping_pong_rate
from matplotlib.figure import Figure
from performance_page import PAGE, publish, table
from process_cpu import usage
from protocol_floor import floor_rate

from fwds_bringup.dds.orchestrator import Status, run
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import RunOptions
from fwds_bringup.scenario.generate import new_scenario
from fwds_bringup.scenario.scenario import Scenario, parse_scenario
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine
from fwds_kinematics.errors import FwdsError
from fwds_kinematics.shapes import Shape
from fwds_sim.wire.contract import RunMode

LOCKSTEP_FOLLOWERS = (2, 5, 10, 20, 50)
REALTIME_FOLLOWERS = (2, 5, 10, 20, 35, 50)
SPACING = 3.0
"""Metres between slots of the generated grid."""
FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
PER_NODE_MAX = 20
"""The most followers measured in lockstep one process per node, and for the protocol floor
(one stand-in process per node): with 50 (102 processes on 2 cores) the start gate had not
opened after 10 minutes (2026-12-18)."""


def scenario(followers: int, duration: float) -> Scenario:
    """A generated grid of ``followers`` behind a leader on a circle, ``duration`` s long."""
    text = new_scenario(followers, Shape.GRID, SPACING).replace(
        "duration: 60.0", f"duration: {duration!r}")
    return parse_scenario(text, f"bench_scale_{followers}")


def lockstep_rate(followers: int, steps: int, layout: Layout, out: Path,
                  engine: Engine = DEFAULT_ENGINE) -> float | None:
    """Lockstep steps/s (gate to end) of one run; None if it failed (said why)."""
    result = run(scenario(followers, steps * 0.01),
                 RunOptions(out, RunMode.LOCKSTEP, overwrite=True, figures=False, layout=layout,
                            engine=engine))
    if result.status is not Status.OK or result.recording is None:
        print(f"lockstep, {followers} followers, {layout.value}: ended {result.status.value}")
        return None
    return steps / result.recording.run_seconds


@dataclass(frozen=True)
class Failed:
    """A realtime run that did not end with an analysis: why."""

    reason: str

    @property
    def carried(self) -> bool:
        return False


@dataclass(frozen=True)
class Capacity:
    """One realtime run's load figures."""

    p50_ms: float
    p99_ms: float
    max_ms: float
    deadline_ms: float
    missed: int
    dropouts: int
    cpu_per_robot: float
    """% of one core, averaged over the run (start-up and the analysis included)."""
    rss_per_robot_mb: float
    rss_total_mb: float
    gate_s: float

    @property
    def carried(self) -> bool:
        """p99 under one controller period, nothing late, nothing lost by the recorder."""
        return self.p99_ms < self.deadline_ms and self.missed == 0 and self.dropouts == 0


def realtime_capacity(followers: int, seconds: float, layout: Layout,
                      out: Path, engine: Engine = DEFAULT_ENGINE) -> Capacity | Failed:
    """Run ``followers`` in realtime for ``seconds`` in ``layout`` and read its load."""
    try:
        result, cpu, peak = usage(lambda: run(scenario(followers, seconds), RunOptions(
            out, RunMode.REALTIME, overwrite=True, figures=False, layout=layout,
            engine=engine)))
    except FwdsError as error:  # an overloaded recorder can miss a follower altogether
        return Failed(str(error))
    if result.status is not Status.OK or result.recording is None or result.summary is None:
        return Failed(f"the run ended {result.status.value}")
    metrics = result.summary.metrics
    latency = metrics["latency"]
    robots = followers + 1
    wall = result.recording.gate_seconds + result.recording.run_seconds
    return Capacity(
        p50_ms=latency["p50_ms"] or 0.0, p99_ms=latency["p99_ms"] or 0.0,
        max_ms=latency["max_ms"] or 0.0, deadline_ms=latency["deadline_ms"] or 0.0,
        missed=metrics.get("missed_deadlines") or 0,
        dropouts=metrics.get("recorder_dropouts", 0),
        cpu_per_robot=100.0 * cpu / wall / robots, rss_per_robot_mb=peak / 2**20 / robots,
        rss_total_mb=peak / 2**20, gate_s=result.recording.gate_seconds)


def _layouts(text: str) -> list[Layout]:
    return [Layout(name) for name in text.split(",")]


def _counts(text: str) -> list[int]:
    return [int(n) for n in text.split(",") if n]


Table = tuple[list[str], list[list[str]]]
"""A table's header and rows (cells)."""


def _lockstep_table(rates: dict[tuple[int, Layout], list[float]],
                    floors: dict[int, list[float]],
                    layouts: Sequence[Layout], steps: dict[int, int], repeats: int) -> Table:
    """Print the lockstep table; return it."""
    print(f"\nlockstep steps/s, median of {repeats} up to leader + 5, one run beyond (range)")
    header = ["followers", "steps", *(layout.value for layout in layouts), "protocol floor",
              "best layout's step / floor's step"]
    rows = []
    for n in sorted(floors):
        medians = {layout: statistics.median(rates[n, layout]) for layout in layouts
                   if rates.get((n, layout))}
        cells = [f"{medians[layout]:.0f} ({min(rates[n, layout]):.0f}-"
                 f"{max(rates[n, layout]):.0f})" if layout in medians
                 else "failed" if (n, layout) in rates else "not run"
                 for layout in layouts]
        measured = floors[n]
        floor = statistics.median(measured) if measured else None
        best = f"{floor / max(medians.values()):.2f}" if medians and floor else "-"
        floor_cell = ("-" if floor is None else f"{floor:.0f}" if len(measured) == 1
                      else f"{floor:.0f} ({min(measured):.0f}-{max(measured):.0f})")
        rows.append([str(n), str(steps[n]), *cells, floor_cell, best])
    print(table(header, rows))
    return header, rows


def _capacity_table(capacity: dict[tuple[int, Layout], Capacity | Failed],
                    seconds: float) -> Table:
    """Print the realtime table and each layout's N_max; return the table."""
    print(f"\nrealtime, {seconds:g} s runs (cars 100 Hz, controllers 50 Hz)")
    header = ["followers", "layout", "latency p50 / p99 / max (ms)", "late",
              "CPU per robot (%)", "RSS per robot / total (MB)", "to the gate (s)",
              "lost by the recorder"]
    print("| " + " | ".join(header) + " |")
    print("|---|---|---|---|---|---|---|---|")
    rows = []
    for (n, layout), c in sorted(capacity.items(), key=lambda item: (item[0][0],
                                                                     item[0][1].value)):
        if isinstance(c, Failed):
            print(f"| {n} | {layout.value} | failed: {c.reason} | | | | | |")
            rows.append([str(n), layout.value, f"failed: {c.reason}", *[""] * 5])
            continue
        cells = [str(n), layout.value, f"{c.p50_ms:.1f} / {c.p99_ms:.1f} / {c.max_ms:.1f}",
                 str(c.missed), f"{c.cpu_per_robot:.1f}",
                 f"{c.rss_per_robot_mb:.0f} / {c.rss_total_mb:.0f}", f"{c.gate_s:.1f}",
                 str(c.dropouts)]
        print("| " + " | ".join(cells) + " |")
        rows.append(cells)
    for layout, n_max in n_maxes(capacity).items():
        print(f"N_max, {layout.value}: {n_max if n_max is not None else 'none measured'}")
    return header, rows


def n_maxes(capacity: dict[tuple[int, Layout], Capacity | Failed]) -> dict[Layout, int | None]:
    """Each layout's largest count carried (None: none measured was)."""
    carried: dict[Layout, int | None] = {}
    for layout in dict.fromkeys(layout for _, layout in capacity):
        counts = [n for (n, lay), c in capacity.items() if lay is layout and c.carried]
        carried[layout] = max(counts) if counts else None
    return carried


def _figures(rates: dict[tuple[int, Layout], list[float]],
             capacity: dict[tuple[int, Layout], Capacity | Failed], layouts: Sequence[Layout],
             folder: Path) -> list[Path]:
    """Draw the figures of what was measured into ``folder``; return their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    drawn = []
    for name, title, ylabel, series in (
            ("scale_steps.png", "lockstep steps/s", "steps/s (median)",
             {layout: {n: statistics.median(v) for (n, lay), v in rates.items()
                       if lay is layout and v} for layout in layouts}),
            ("scale_latency.png", "realtime command latency p99", "p99 (ms)",
             {layout: {n: c.p99_ms for (n, lay), c in capacity.items()
                       if lay is layout and isinstance(c, Capacity)}
              for layout in layouts})):
        if not any(series.values()):
            continue  # nothing measured for it in this invocation: keep the figure there
        figure = Figure(figsize=(6.0, 4.0))
        axes = figure.subplots()
        for layout, points in series.items():
            if points:
                counts = sorted(points)
                axes.plot(counts, [points[n] for n in counts], marker="o", label=layout.value)
        deadlines = [c.deadline_ms for c in capacity.values() if isinstance(c, Capacity)]
        if name == "scale_latency.png" and deadlines:
            axes.axhline(deadlines[0], color="grey", linestyle="--", label="controller period")
        axes.set(xlabel="followers", ylabel=ylabel, title=title, yscale="log")
        axes.legend()
        axes.grid(True, which="both", alpha=0.3)
        figure.tight_layout()
        figure.savefig(folder / name, dpi=100)
        print(f"wrote {folder / name}")
        drawn.append(folder / name)
    return drawn


FIGURE_TEXT = {
    "scale_steps.png": "lockstep steps/s against followers, per layout",
    "scale_latency.png": "realtime command latency p99 against followers, per layout",
}


@dataclass(frozen=True)
class Invocation:
    """What one invocation measured, and with what, for its section."""

    repeats: int
    seconds: float
    engine: Engine
    layouts: Sequence[Layout]
    rates: dict[tuple[int, Layout], list[float]]
    capacity: dict[tuple[int, Layout], Capacity | Failed]
    trips: float
    """The raw ping-pong's round trips/s."""
    figures: Path
    """Where the page's figures are."""
    drawn: Sequence[str]
    """The figures drawn from this invocation's figures."""


def fastest(rates: dict[tuple[int, Layout], list[float]], layouts: Sequence[Layout]
            ) -> dict[Layout, list[int]]:
    """The follower counts at which each layout had the highest median steps/s."""
    wins: dict[Layout, list[int]] = {}
    for n in sorted({n for n, _ in rates}):
        medians = {layout: statistics.median(rates[n, layout]) for layout in layouts
                   if rates.get((n, layout))}
        if medians:
            wins.setdefault(max(medians, key=lambda layout: medians[layout]), []).append(n)
    return wins


def _embedded(name: str, folder: Path) -> str:
    """A markdown image of figure ``name`` in ``folder``, linked from the page."""
    return f"![{FIGURE_TEXT[name]}]({os.path.relpath(folder / name, PAGE.parent)})"


def body(run: Invocation, lockstep: Table, realtime: Table) -> str:
    """The section of docs/performance.md: the tables as printed, the figures drawn, and what
    they show."""
    ratios = [float(row[-1]) for row in lockstep[1] if row[-1] != "-"]
    parts = []
    if lockstep[1]:
        parts += [
            "Generated formations (`fwds scenario new`: a grid 3 m apart, the leader on a "
            f"circle), the nodes on the `{run.engine.value}` engine. Lockstep steps/s from the "
            "start gate to the end, "
            + (f"median of {run.repeats} runs and range up to leader + 5 (the layouts "
               "alternated in each round), one run beyond" if run.repeats > 1
               else "one run of each layout at each count")
            + "; the protocol floor "
            "(stand-ins carrying the same messages between one process per node, doing nothing "
            "else) measured in each round after its layouts, in the same invocation.",
            table(*lockstep),
        ]
    findings = []
    wins = fastest(run.rates, run.layouts)
    if len(run.layouts) > 1 and wins:
        findings.append("The fastest layout: " + "; ".join(
            f"`{layout.value}` at {', '.join(map(str, counts))} followers"
            for layout, counts in wins.items()) + ".")
    if ratios:
        lo, hi = f"{min(ratios):.2f}", f"{max(ratios):.2f}"
        findings.append("The fastest layout's step took " + (lo if lo == hi else f"{lo}-{hi}")
                        + " times the protocol floor's.")
    trips = f"The raw rclpy ping-pong between two processes ran {run.trips:,.0f} round trips/s"
    best: dict[int, float] = {}
    for (n, _), values in run.rates.items():
        if values:
            best[n] = max(best.get(n, 0.0), statistics.median(values))
    if best:
        least = min(best)
        trips += (f", {run.trips / best[least]:.1f} per step of the fastest layout at {least} "
                  "followers")
    findings.append(trips + ".")
    parts.append(" ".join(findings))
    if "scale_steps.png" in run.drawn:
        parts.append(_embedded("scale_steps.png", run.figures))
    if realtime[1]:
        parts += [
            f"Realtime, {run.seconds:g} s runs (cars 100 Hz, controllers 50 Hz): latency is "
            "the recorder's receive time of a command minus the state stamp it answers; late: "
            "commands later than one controller period; CPU per robot the run's processes' "
            "CPU from launch to the end of the analysis over the gate-to-end wall time and the "
            "robots; RSS the most the processes held together at one sample; lost: states the "
            "cars published that the bag lacks. Each layout is measured upwards until a count "
            "it does not carry.",
            table(*realtime),
            "N_max, the most followers with p99 under one controller period, nothing late and "
            "nothing lost: " + "; ".join(
                f"`{layout.value}` {'none measured' if n is None else n}"
                for layout, n in n_maxes(run.capacity).items()) + ".",
        ]
        if "scale_latency.png" in run.drawn:
            parts.append(_embedded("scale_latency.png", run.figures))
    return "\n\n".join(parts)


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000,
                        help="lockstep steps for leader + 2 (fewer for more followers)")
    parser.add_argument("--repeats", type=int, default=3, help="lockstep runs per case")
    parser.add_argument("--seconds", type=float, default=60.0, help="realtime run length")
    parser.add_argument("--layouts", default=",".join(layout.value for layout in Layout))
    parser.add_argument("--lockstep-followers", default=",".join(map(str, LOCKSTEP_FOLLOWERS)))
    parser.add_argument("--realtime-followers", default=",".join(map(str, REALTIME_FOLLOWERS)))
    parser.add_argument("--figures", type=Path, default=FIGURES)
    parser.add_argument("--engine", choices=[e.value for e in Engine],
                        default=DEFAULT_ENGINE.value, help="the nodes' step functions")
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section, write neither docs/performance.md nor the "
                             "figures")
    args = parser.parse_args()
    layouts = _layouts(args.layouts)
    engine = Engine(args.engine)
    rates: dict[tuple[int, Layout], list[float]] = {}
    floors: dict[int, list[float]] = {}
    capacity: dict[tuple[int, Layout], Capacity | Failed] = {}
    # Fewer steps for a bigger formation, whose steps take proportionally longer, and one run
    # past leader + 5 (their start alone takes up to minutes).
    steps = {n: max(200, args.steps * 2 // n) for n in _counts(args.lockstep_followers)}
    with tempfile.TemporaryDirectory(prefix="bench_scale_") as tmp:
        folder = Path(tmp)
        for n, count in steps.items():
            floors[n] = []
            # The floor in each round, after its layouts: the machine's speed drifts by a
            # fifth within an invocation, so one floor for all rounds skews the ratio.
            for round_ in range(args.repeats if n <= 5 else 1):
                for layout in layouts:
                    if layout is Layout.PER_NODE and n > PER_NODE_MAX:
                        continue
                    rate = lockstep_rate(n, count, layout, folder / "run", engine)
                    rates.setdefault((n, layout), []).extend(() if rate is None else (rate,))
                    print(f"lockstep, {n} followers, {layout.value}: {rate} steps/s",
                          flush=True)
                if n > PER_NODE_MAX:
                    continue  # the floor is one stand-in process per node
                floor_folder = folder / f"floor_{n}_{round_}"
                floor_folder.mkdir()
                try:
                    floors[n].append(floor_rate(scenario(n, count * 0.01), floor_folder))
                    print(f"protocol floor, {n} followers: {floors[n][-1]:.0f} steps/s",
                          flush=True)
                except SystemExit as error:  # its stand-ins did not all match in time
                    print(f"protocol floor, {n} followers: {error}")
        for layout in layouts:
            for n in _counts(args.realtime_followers):
                capacity[n, layout] = realtime_capacity(n, args.seconds, layout,
                                                        folder / "realtime", engine)
                print(f"realtime, {n} followers, {layout.value}: {capacity[n, layout]}",
                      flush=True)
                if not capacity[n, layout].carried:
                    break
    trips = ping_pong_rate(5.0)
    lockstep = _lockstep_table(rates, floors, layouts, steps, args.repeats)
    print(f"raw rclpy ping-pong: {trips:,.0f} round trips/s")
    realtime = _capacity_table(capacity, args.seconds)
    if args.no_publish:
        with tempfile.TemporaryDirectory(prefix="bench_scale_figures_") as scratch:
            drawn = _figures(rates, capacity, layouts, Path(scratch))
            print("(--no-publish: the figures are drawn into a temporary directory, not kept)")
    else:
        drawn = _figures(rates, capacity, layouts, args.figures)
    run = Invocation(args.repeats, args.seconds, engine, layouts, rates, capacity, trips,
                     args.figures, [path.name for path in drawn])
    text = body(run, lockstep, realtime)
    if args.no_publish:
        print(f"\n{text}")
    else:
        publish("scale", text)

if __name__ == "__main__":
    main()
