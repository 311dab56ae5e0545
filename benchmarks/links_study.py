"""The imperfect-links study: docs/links.md and docs/links/*.png (``make links-study``).

On the default scenario, the 10 m circle at 5 m/s and the figure-eight (each cut to 30 s),
every follower's posture link is impaired in turn by a delay, independent loss, burst loss
(Gilbert-Elliott, a fifth of the messages in bad bursts of a given mean length) and an outage
starting at 12 s;
each of the five controllers (default gains and reference) runs with and without prediction
(``horizon`` 0.5 s, the stale timeout). The formation error is each follower's distance from
its eq. (11) slot of where the leader really is, from 10 s (after the first convergence) to
the end; a cell shows the worst follower's RMS and max. Batch runs (the numpy engine, which
has the link model), two at a time.

    ./fwds-env python benchmarks/links_study.py [--jobs 2] [--out docs] [--render]

The runs' figures go to ``docs/links/runs.json``; ``--render`` redraws the page and figures
from it without running anything.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fwds_bringup.scenario.scenario import Scenario, load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import SimResult, simulate
from fwds_kinematics.controllers import LAWS, MPC_FALLBACK, ControllerName
from fwds_kinematics.follower import ControllerSpec
from fwds_kinematics.formation import slot_error as formation_slot_error
from fwds_kinematics.leader_input import STALE_TIMEOUT
from fwds_kinematics.link import Bursts, Links, LinkSpec

SCENARIOS = ("default", "circle_10m_5ms", "figure_eight")
"""The issue's two circles, and a path whose inputs change (a circle's are constant, so a
prediction with the inputs held is exact there)."""
DURATION = 30.0
SETTLED = 10.0
"""The error is measured from here (s): every controller has converged by then without
impairments (or never does)."""
OUTAGE_START = 12.0
HORIZON = STALE_TIMEOUT
BAD_SHARE = 0.2
SEED = 1

SWEEPS: dict[str, tuple[str, Sequence[float]]] = {
    "delay": ("delay (ms)", (0.0, 0.05, 0.1, 0.2, 0.3, 0.5)),
    "loss": ("independent loss (%)", (0.0, 0.2, 0.4, 0.6, 0.8)),
    "bursts": ("mean burst length (messages), a fifth of them in bursts", (0.0, 5.0, 20.0,
                                                                           50.0)),
    "outage": ("outage length (s), from 12 s", (0.0, 1.0, 2.0, 4.0)),
}


def link_of(sweep: str, value: float) -> LinkSpec:
    """The posture link of one point of a sweep (0: perfect)."""
    if value == 0.0:
        return LinkSpec(seed=SEED)
    if sweep == "delay":
        return LinkSpec(delay=value, seed=SEED)
    if sweep == "loss":
        return LinkSpec(loss=value, seed=SEED)
    if sweep == "bursts":
        r = 1.0 / value  # the bad state lasts 1 / r messages on average
        return LinkSpec(bursts=Bursts(p=r * BAD_SHARE / (1.0 - BAD_SHARE), r=r), seed=SEED)
    return LinkSpec(outages=((OUTAGE_START, OUTAGE_START + value),), seed=SEED)


@dataclass(frozen=True)
class Case:
    scenario: str
    controller: ControllerName
    predict: bool
    sweep: str
    value: float


@dataclass(frozen=True)
class Outcome:
    case: Case
    rms: float
    """The worst follower's RMS slot error (m) from :data:`SETTLED`."""
    peak: float
    diverged: bool
    stale_time: float
    """The most any follower spent on stale input (s)."""
    seconds: float
    solve_p50: float = math.nan
    """The planner's median solve (s) over every follower's solves (NaN: a closed-form law)."""
    solve_p99: float = math.nan
    fallbacks: int = 0
    """The planner's steps handed to the fallback law, over the followers."""


def _scenario(case: Case) -> Scenario:
    scenario = load_scenario(resolve(case.scenario))
    law = LAWS[case.controller]
    return scenario.with_controller(ControllerSpec(case.controller, law.gains_type(),
                                                   law.default_reference))


def slot_error(result: SimResult, scenario: Scenario, i: int) -> np.ndarray:
    """Follower ``i``'s distance (m) from its slot of the leader's true posture, per sample."""
    return formation_slot_error(result.followers[i].car.posture, result.leader.posture,
                                scenario.formation.followers[i].slot)


def run_case(case: Case) -> Outcome:
    """One batch run of the study and its figures."""
    started = time.perf_counter()
    scenario = _scenario(case)
    spec = link_of(case.sweep, case.value)
    links = Links({f.name: spec for f in scenario.formation.followers},
                  HORIZON if case.predict else 0.0)
    timing = dataclasses.replace(scenario.timing, duration=DURATION)
    result = simulate(scenario.formation, scenario.initial, timing, links)
    window = result.time >= SETTLED
    rms, peak, stale = 0.0, 0.0, 0.0
    diverged = False
    for i, follower in enumerate(result.followers):
        error = slot_error(result, scenario, i)[window]
        finite = error[np.isfinite(error)]
        rms = max(rms, float(np.sqrt(np.mean(finite**2))) if finite.size else np.inf)
        peak = max(peak, float(finite.max()) if finite.size else np.inf)
        diverged |= bool(np.any(follower.diverged)) or finite.size < error.size
        if follower.link is not None:
            stale = max(stale, float(np.count_nonzero(follower.link.stale)) * timing.dt)
    planners = [f.planner for f in result.followers if f.planner is not None]
    solves = np.concatenate([p.solve_time[np.isfinite(p.solve_time)] for p in planners]
                            or [np.empty(0)])
    p50, p99 = ((float(np.percentile(solves, 50)), float(np.percentile(solves, 99)))
                if solves.size else (math.nan, math.nan))
    return Outcome(case, rms, peak, diverged, stale, time.perf_counter() - started, p50, p99,
                   sum(int(p.fallbacks[-1]) for p in planners))


def cases() -> list[Case]:
    """Every run: the perfect link once per scenario and controller (prediction has nothing
    to make up for), then each sweep's points with and without prediction."""
    found = []
    for scenario in SCENARIOS:
        for controller in ControllerName:
            found.append(Case(scenario, controller, False, "perfect", 0.0))
            for sweep, (_, values) in SWEEPS.items():
                found += [Case(scenario, controller, predict, sweep, value)
                          for value in values if value for predict in (False, True)]
    return found


def _lookup(outcomes: list[Outcome], scenario: str, controller: ControllerName, predict: bool,
            sweep: str, value: float) -> Outcome:
    for o in outcomes:
        c = o.case
        if (c.scenario, c.controller) != (scenario, controller):
            continue
        if value == 0.0 and c.sweep == "perfect":
            return o
        if (c.sweep, c.value, c.predict) == (sweep, value, predict):
            return o
    raise KeyError(scenario, controller, predict, sweep, value)


def _shown(value: float, sweep: str) -> str:
    if sweep == "delay":
        return f"{value * 1000:g}"
    if sweep == "loss":
        return f"{value * 100:g}"
    return f"{value:g}"


def _length(metres: float) -> str:
    """A length in mm below a metre, in m above (three figures)."""
    return f"{metres * 1000:.3g} mm" if metres < 1.0 else f"{metres:.3g} m"


def _cell(o: Outcome) -> str:
    if o.diverged:
        return "diverged"
    return f"{_length(o.rms)} / {_length(o.peak)}"


def figure(outcomes: list[Outcome], sweep: str, path: Path) -> None:
    """RMS slot error against the sweep's value: a panel per scenario, a colour per
    controller, dashed with prediction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label, values = SWEEPS[sweep]
    fig, axes = plt.subplots(1, len(SCENARIOS), figsize=(13, 3.8), sharey=True)
    for ax, scenario in zip(axes, SCENARIOS, strict=True):
        for colour, controller in zip(("C0", "C1", "C2", "C3", "C4"), ControllerName,
                                      strict=True):
            for predict in (False, True):
                rms = [_lookup(outcomes, scenario, controller, predict, sweep, v)
                       for v in values]
                shown = [np.nan if o.diverged else o.rms for o in rms]
                ax.plot([float(_shown(v, sweep)) for v in values], shown, color=colour,
                        linestyle="--" if predict else "-", marker="o", markersize=3,
                        label=f"{controller.value}{' + prediction' if predict else ''}")
        ax.set_title(scenario)
        ax.set_xlabel(label)
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel(f"RMS slot error from {SETTLED:g} s (m)")
    axes[-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _best(outcomes: list[Outcome], sweep: str) -> tuple[ControllerName, bool, float]:
    """The controller and prediction setting with the lowest mean RMS over a sweep's
    impaired points and the scenarios (a divergence counts as infinite)."""
    scores = {}
    _, values = SWEEPS[sweep]
    for controller in ControllerName:
        for predict in (False, True):
            rms = [_lookup(outcomes, s, controller, predict, sweep, v).rms
                   if not _lookup(outcomes, s, controller, predict, sweep, v).diverged
                   else np.inf for s in SCENARIOS for v in values if v]
            scores[controller, predict] = float(np.mean(rms))
    (controller, predict), score = min(scores.items(), key=lambda item: item[1])
    return controller, predict, score


def page(outcomes: list[Outcome], seconds: float, jobs: int) -> str:
    """docs/links.md."""
    lines = [
        "# Imperfect links: how each controller degrades",
        "",
        "Generated by `make links-study` (`benchmarks/links_study.py`; do not edit by hand).",
        f"{len(outcomes)} batch runs in {seconds / 60:.1f} min on {jobs} processes. Each "
        "shipped scenario (default; the 10 m circle at 5 m/s; the figure-eight) is cut to "
        f"{DURATION:g} s; every follower's posture link gets the impairment (each its own "
        f"draws, seed {SEED}); each controller runs at its default gains and reference, "
        f"without and with prediction (`prediction: {{kind: model, horizon: {HORIZON:g}}}`). "
        "The formation error is each follower's distance from its eq. (11) slot of where the "
        f"leader really is, from {SETTLED:g} s to the end; a cell is the worst follower's "
        "RMS / max (\"diverged\": a follower passed the divergence distance or its "
        "error stopped being finite). Past the stale timeout "
        f"({STALE_TIMEOUT:g} s without a posture) a follower slows to a stop, and tracks "
        "again when postures return. `paper` is the law as printed (eqs. 23-24 on eq. 11 as "
        "printed, docs/math.md): it does not hold the formation even on a perfect link (each "
        "table's first row), and is here for completeness.",
        "",
    ]
    for sweep, (label, values) in SWEEPS.items():
        lines += [f"## Against {label}", "", f"![{sweep}](links/{sweep}.png)", ""]
        for scenario in SCENARIOS:
            header = "| " + label + " | " + " | ".join(
                f"{c.value}{' + pred.' if p else ''}" for c in ControllerName
                for p in (False, True)) + " |"
            lines += [f"{scenario}:", "", header,
                      "|" + "---|" * (1 + 2 * len(ControllerName))]
            for value in values:
                cells = [_cell(_lookup(outcomes, scenario, c, p, sweep, value))
                         for c in ControllerName for p in (False, True)]
                lines.append(f"| {_shown(value, sweep)} | " + " | ".join(cells) + " |")
            lines.append("")
        controller, predict, score = _best(outcomes, sweep)
        lines += [f"Lowest mean RMS over the impaired points of every scenario: "
                  f"**{controller.value}** {'with' if predict else 'without'} prediction "
                  f"({_length(score)}).", ""]
    lines += _solve_times(outcomes)
    stale = [o for o in outcomes if o.case.sweep == "outage" and not o.case.predict]
    longest = max(stale, key=lambda o: o.stale_time)
    lines += ["## What to pick", "", *_advice(outcomes), "",
              f"An outage is stale input for its length less the stale timeout: the longest "
              f"({longest.case.value:g} s) kept a follower stopped on stale input for "
              f"{longest.stale_time:.2f} s.", ""]
    return "\n".join(lines)


def _solve_times(outcomes: list[Outcome]) -> list[str]:
    """The planner's solve times and fallbacks, per scenario and sweep point."""
    planned = [o for o in outcomes if np.isfinite(o.solve_p50)]
    if not planned:
        return []
    lines = ["## The planner's solve times", "",
             "`mpc`'s solves in these runs (wall time, two runs sharing the machine's cores): "
             "median / 99th percentile over both followers' solves, and the steps handed to "
             f"its fallback law (`{MPC_FALLBACK.value}`).", ""]
    header = "| sweep | value | " + " | ".join(
        f"{scenario}{' + pred.' if p else ''}" for scenario in SCENARIOS
        for p in (False, True)) + " |"
    lines += [header, "|" + "---|" * (2 + 2 * len(SCENARIOS))]
    for sweep, (_, values) in SWEEPS.items():
        for value in values:
            cells = []
            for scenario in SCENARIOS:
                for predict in (False, True):
                    o = _lookup(outcomes, scenario, ControllerName.MPC, predict, sweep, value)
                    cells.append(f"{o.solve_p50 * 1e3:.1f} / {o.solve_p99 * 1e3:.1f} ms"
                                 + (f", {o.fallbacks} fb." if o.fallbacks else ""))
            lines.append(f"| {sweep} | {_shown(value, sweep)} | " + " | ".join(cells) + " |")
    slowest = max(planned, key=lambda o: o.solve_p99)
    fell = sum(o.fallbacks for o in planned)
    lines += ["", f"The slowest 99th percentile, {slowest.solve_p99 * 1e3:.1f} ms, is on "
              f"{slowest.case.scenario} ({slowest.case.sweep} "
              f"{_shown(slowest.case.value, slowest.case.sweep)}); "
              f"{fell} step{'' if fell == 1 else 's'} fell back over all {len(planned)} "
              "runs.", ""]
    return lines


def _ratio(outcomes: list[Outcome], controller: ControllerName, sweep: str,
           value: float) -> list[float]:
    """RMS with prediction over RMS without, per scenario."""
    ratios = []
    for scenario in SCENARIOS:
        without = _lookup(outcomes, scenario, controller, False, sweep, value)
        with_ = _lookup(outcomes, scenario, controller, True, sweep, value)
        ratios.append(np.inf if with_.diverged else
                      0.0 if without.diverged else with_.rms / without.rms)
    return ratios


def _advice(outcomes: list[Outcome]) -> list[str]:
    """The page's recommendation, from the figures."""
    overall = {}
    for controller in ControllerName:
        for predict in (False, True):
            ranks = []
            for sweep, (_, values) in SWEEPS.items():
                for scenario in SCENARIOS:
                    for value in values:
                        if not value:
                            continue
                        row = sorted(
                            (np.inf if o.diverged else o.rms, c, p)
                            for c in ControllerName for p in (False, True)
                            for o in [_lookup(outcomes, scenario, c, p, sweep, value)])
                        ranks.append(next(i for i, (_, c, p) in enumerate(row)
                                          if (c, p) == (controller, predict)))
            overall[controller, predict] = float(np.mean(ranks))
    (controller, predict), rank = min(overall.items(), key=lambda item: item[1])
    delay_ratio = _ratio(outcomes, controller, "delay", 0.2)
    loss_ratio = _ratio(outcomes, controller, "loss", 0.4)
    helps = all(r < 1.0 for r in delay_ratio)
    diverging = sorted({f"{o.case.controller.value} ({o.case.scenario}, {o.case.sweep} "
                        f"{_shown(o.case.value, o.case.sweep)})" for o in outcomes
                        if o.diverged})
    return [
        f"- Controller: **{controller.value}**, which has the best mean rank "
        f"({rank:.1f}, 0 = best of the {2 * len(ControllerName)} settings) over every "
        "impaired point of every sweep on every scenario.",
        f"- Prediction: **{'on' if helps else 'off'}**. With {controller.value}, at 200 ms "
        "delay it multiplies the RMS error by "
        + ", ".join(f"{r:.3f}" for r in delay_ratio)
        + f" ({', '.join(SCENARIOS)}), at 40 % loss by "
        + ", ".join(f"{r:.3f}" for r in loss_ratio) + ".",
        "- Diverged: " + ("none." if not diverging else "; ".join(diverging) + "."),
    ]


def save(outcomes: list[Outcome], seconds: float, jobs: int, path: Path) -> None:
    """The runs' figures as JSON (non-finite values as null)."""
    def number(value: float) -> float | None:
        return value if np.isfinite(value) else None

    rows = [{"scenario": o.case.scenario, "controller": o.case.controller.value,
             "predict": o.case.predict, "sweep": o.case.sweep, "value": o.case.value,
             "rms_m": number(o.rms), "max_m": number(o.peak), "diverged": o.diverged,
             "stale_time_s": o.stale_time, "seconds": o.seconds,
             "solve_p50_s": number(o.solve_p50), "solve_p99_s": number(o.solve_p99),
             "fallbacks": o.fallbacks} for o in outcomes]
    path.write_text(json.dumps({"seconds": seconds, "jobs": jobs, "runs": rows}, indent=1)
                    + "\n", encoding="utf-8")


def load(path: Path) -> tuple[list[Outcome], float, int]:
    """What :func:`save` wrote."""
    document = json.loads(path.read_text(encoding="utf-8"))
    outcomes = [Outcome(Case(r["scenario"], ControllerName(r["controller"]), r["predict"],
                             r["sweep"], r["value"]),
                        np.inf if r["rms_m"] is None else r["rms_m"],
                        np.inf if r["max_m"] is None else r["max_m"], r["diverged"],
                        r["stale_time_s"], r["seconds"],
                        math.nan if r["solve_p50_s"] is None else r["solve_p50_s"],
                        math.nan if r["solve_p99_s"] is None else r["solve_p99_s"],
                        r["fallbacks"]) for r in document["runs"]]
    return outcomes, float(document["seconds"]), int(document["jobs"])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("docs"))
    parser.add_argument("--render", action="store_true",
                        help="redraw from <out>/links/runs.json, running nothing")
    args = parser.parse_args()
    folder = args.out / "links"
    folder.mkdir(parents=True, exist_ok=True)
    if args.render:
        outcomes, seconds, jobs = load(folder / "runs.json")
    else:
        started = time.perf_counter()
        with ProcessPoolExecutor(args.jobs) as pool:
            outcomes = list(pool.map(run_case, cases(), chunksize=1))
        seconds, jobs = time.perf_counter() - started, args.jobs
        save(outcomes, seconds, jobs, folder / "runs.json")
    for sweep in SWEEPS:
        figure(outcomes, sweep, folder / f"{sweep}.png")
    (args.out / "links.md").write_text(page(outcomes, seconds, jobs), encoding="utf-8")
    print(f"{len(outcomes)} runs in {seconds:.0f} s; wrote {args.out / 'links.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
