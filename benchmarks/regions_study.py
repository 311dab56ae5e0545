"""The regions of attraction: docs/regions.md and docs/regions/*.png (``make regions``).

Runs every sweep spec of docs/regions/ (``fwds sweep``, on the compiled engine where it can)
and keeps each one's rows as docs/regions/<spec>.parquet; every number of the page is
computed from those files, and ``--render`` redraws the page and its figures from them,
running nothing (a test checks that the checked-in page is what it makes).

    ./fwds-env python benchmarks/regions_study.py [--workers 2] [--out docs] [--render]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fwds_bringup.sweep.report import latest_convergence, region_panel
from fwds_bringup.sweep.runner import SweepOptions, sweep
from fwds_bringup.sweep.spec import load_spec
from fwds_kinematics.controllers import LAWS, ControllerName

Row = dict[str, Any]
LAW_ORDER = ("front_point", "cascade", "backstepping", "paper")
X, Y = "robots.follower1.initial.x", "robots.follower1.initial.y"
HEADING = "robots.follower1.initial.theta_deg"
DELAY, LOSS, PREDICTION = "links.posture.delay", "links.posture.loss", "links.prediction.kind"
PAPER_START = (1.5, 1.5, -15.0)
"""follower1's start in the paper (and the default scenario): x, y (m), heading (deg)."""
GAIN_PAIRS = {"front_point": ("k_x", "k_y"), "cascade": ("k0", "lam"),
              "backstepping": ("k1", "k2"), "paper": ("k1", "k2")}
"""Each law's two main gains, which its gains study sweeps."""
SMALLEST = 1e-6
"""Lengths below this (m) are shown as below it: the solver's rounding, not a distance."""
LINK_STUDIES = {"the default circle": ("links_delay", "links_loss"),
                "the figure-eight": ("links_delay_eight", "links_loss_eight")}
"""Per scenario, its delay study and its loss study."""
STUDIES = ("start", *(f"gains_{law}" for law in LAW_ORDER),
           *(name for pair in LINK_STUDIES.values() for name in pair))
"""The specs of docs/regions/, by name, in the page's order."""


def run_studies(folder: Path, workers: int) -> None:
    """Run each study's spec and keep its rows as ``folder/<study>.parquet``."""
    for study in STUDIES:
        spec = load_spec(folder / f"{study}.yaml")
        with tempfile.TemporaryDirectory() as scratch:
            result = sweep(spec, SweepOptions(Path(scratch) / "out", workers=workers))
            shutil.copyfile(result.results, folder / f"{study}.parquet")
        print(f"{study}: {result.rows} cases, {result.failed} could not run", file=sys.stderr)


def load(folder: Path) -> dict[str, list[Row]]:
    """Every study's rows, from its Parquet."""
    import pyarrow.parquet as pq

    return {study: pq.read_table(folder / f"{study}.parquet").to_pylist() for study in STUDIES}


def _of(rows: Sequence[Row], **where: Any) -> list[Row]:
    """The rows whose columns (by name, dots and all) hold the values given."""
    return [r for r in rows if all(r[key] == value for key, value in where.items())]


def _values(rows: Sequence[Row], column: str) -> list[Any]:
    return sorted({r[column] for r in rows})


def _num(value: float, digits: int = 3) -> str:
    return f"{value:.{digits}g}"


def _seconds(rows: Sequence[Row]) -> tuple[float, float] | None:
    """The median and latest convergence time (s) of the rows that converged."""
    times = [r["convergence_time_s"] for r in rows if r["converged"]]
    return (float(np.median(times)), max(times)) if times else None


def _length(metres: float | None) -> str:
    if metres is None:
        return "-"
    if metres < SMALLEST:
        return f"< {SMALLEST * 1000:g} mm"
    return f"{metres * 1000:.3g} mm" if metres < 1.0 else f"{metres:.3g} m"


def _reach(converged: int, total: int) -> str:
    """How far a law's region reaches, in words."""
    if converged == total:
        return f"from every one of the {total} starts tried"
    if converged == 0:
        return f"from none of the {total}"
    return f"from {converged} of the {total} ({100 * converged / total:.0f} %): locally"


# -- the starts ---------------------------------------------------------------------------

def start_section(rows: Sequence[Row]) -> list[str]:
    xs, ys, headings = _values(rows, X), _values(rows, Y), _values(rows, HEADING)
    per_heading = len(xs) * len(ys)
    lines = [
        "## Where a follower may start", "",
        f"follower1 starts at x and y each from {_num(xs[0])} to {_num(xs[-1])} m in "
        f"{_num(xs[1] - xs[0])} m steps ({len(xs)} by {len(ys)}, the paper's start "
        f"({_num(PAPER_START[0])}, {_num(PAPER_START[1])}) in the middle), at headings "
        + ", ".join(f"{_num(h)}°" for h in headings)
        + f" (the paper's {_num(PAPER_START[2])}° and a quarter turn apart): "
        f"{len(rows)} cases, 30 s each, the leader and follower2 as in the paper.", "",
    ]
    for law in LAW_ORDER:
        mine = _of(rows, controller=law)
        converged = sum(bool(r["converged"]) for r in mine)
        line = f"- **{law}** converges within the 30 s {_reach(converged, len(mine))}"
        spread = _seconds(mine)
        if spread is not None:
            line += (f", in {_num(spread[0])} s (median; the latest {_num(spread[1])} s)")
        if 0 < converged < len(mine):
            worst = min(headings, key=lambda h: sum(bool(r["converged"])
                                                    for r in _of(mine, **{HEADING: h})))
            line += (f"; it does worst heading {_num(worst)}°, converging from "
                     f"{sum(bool(r['converged']) for r in _of(mine, **{HEADING: worst}))} of "
                     f"{per_heading}")
        if converged == 0:
            blown = sum(bool(r["blown_up"]) for r in mine)
            line += (f": it blows up (its state past the guard) in {blown} of them, and "
                     f"diverges past the divergence distance in "
                     f"{sum(bool(r['diverged']) for r in mine)}")
        lines.append(line + ".")
    header = "| law | " + " | ".join(f"heading {_num(h)}°" for h in headings) + " |"
    lines += ["", "Cases converged of " + str(per_heading) + " per heading, and their median "
              "convergence time:", "", header, "|---" * (len(headings) + 1) + "|"]
    for law in LAW_ORDER:
        cells = []
        for heading in headings:
            here = _of(rows, controller=law, **{HEADING: heading})
            spread = _seconds(here)
            cells.append(f"{sum(bool(r['converged']) for r in here)}"
                         + (f" ({_num(spread[0])} s)" if spread else ""))
        lines.append(f"| {law} | " + " | ".join(cells) + " |")
    return [*lines, "", "![Where follower1 may start, per law and heading](regions/start.png)",
            ""]


def start_figure(rows: Sequence[Row], path: Path) -> None:
    """A map per law (columns) and heading (rows) over follower1's start."""
    from matplotlib.figure import Figure

    headings = _values(rows, HEADING)
    top = latest_convergence(rows)
    figure = Figure(figsize=(3.0 * len(LAW_ORDER) + 1.0, 2.7 * len(headings)),
                    layout="constrained")
    panels = figure.subplots(len(headings), len(LAW_ORDER), sharex=True, sharey=True,
                             squeeze=False)
    shown = None
    for row_panels, heading in zip(panels, headings, strict=True):
        for panel, law in zip(row_panels, LAW_ORDER, strict=True):
            here = _of(rows, controller=law, **{HEADING: heading})
            shown = region_panel(panel, here, X, Y, top)
            panel.plot(*PAPER_START[:2], marker="*", color="k", markersize=8)
            panel.set_title(f"{law}, heading {_num(heading)}°: "
                            f"{sum(bool(r['converged']) for r in here)}/{len(here)}",
                            fontsize=8)
    for panel in panels[-1]:
        panel.set_xlabel("follower1's start x (m)", fontsize=8)
    for panel in panels[:, 0]:
        panel.set_ylabel("start y (m)", fontsize=8)
    panels[0, -1].legend(fontsize=6, loc="upper right")
    if shown is not None:
        figure.colorbar(shown, ax=panels.ravel().tolist(), label="convergence time (s)")
    figure.savefig(path, dpi=90)


# -- the gains ----------------------------------------------------------------------------

def _gain_column(law: str, index: int) -> str:
    return f"controller.gains.{GAIN_PAIRS[law][index]}"


def gains_section(studies: dict[str, list[Row]]) -> list[str]:
    lines = ["## Convergence time against the gains", "",
             "Each law's two main gains, each from a quarter to 16 in octaves (7 by 7 "
             "pairs), its other gains at their defaults, from the paper's start on the "
             "default scenario (40 s):", ""]
    for law in LAW_ORDER:
        rows = studies[f"gains_{law}"]
        a, b = _gain_column(law, 0), _gain_column(law, 1)
        names = GAIN_PAIRS[law]
        converged = [r for r in rows if r["converged"]]
        line = f"- **{law}** ({names[0]}, {names[1]}) converges at {len(converged)} of " \
               f"{len(rows)} pairs"
        if converged:
            fastest = min(converged, key=lambda r: (r["convergence_time_s"], r[a], r[b]))
            slowest = max(converged, key=lambda r: (r["convergence_time_s"], -r[a], -r[b]))
            line += (f": fastest {_num(fastest['convergence_time_s'])} s at "
                     f"{names[0]} {_num(fastest[a])}, {names[1]} {_num(fastest[b])}; slowest "
                     f"{_num(slowest['convergence_time_s'])} s at {names[0]} "
                     f"{_num(slowest[a])}, {names[1]} {_num(slowest[b])}")
        defaults = LAWS[ControllerName(law)].gains_type()
        default = (getattr(defaults, names[0]), getattr(defaults, names[1]))
        at_default = _of(rows, **{a: default[0], b: default[1]})
        if at_default:
            (row,) = at_default
            line += (f"; at its defaults ({_num(default[0])}, {_num(default[1])}) "
                     + (f"{_num(row['convergence_time_s'])} s" if row["converged"]
                        else "it does not converge"))
        failing = [r for r in rows if not r["converged"]]
        if converged and failing:
            line += ("; it fails at " + ", ".join(
                f"({_num(r[a])}, {_num(r[b])})" for r in failing))
        lines.append(line + ".")
    return [*lines, "", "![Convergence time against each law's gains](regions/gains.png)", ""]


def gains_figure(studies: dict[str, list[Row]], path: Path) -> None:
    """A map per law over its two gains (log axes)."""
    from matplotlib.figure import Figure

    top = max(latest_convergence(studies[f"gains_{law}"]) for law in LAW_ORDER)
    figure = Figure(figsize=(3.0 * len(LAW_ORDER) + 1.0, 3.0), layout="constrained")
    panels = figure.subplots(1, len(LAW_ORDER), squeeze=False)[0]
    shown = None
    for panel, law in zip(panels, LAW_ORDER, strict=True):
        rows = studies[f"gains_{law}"]
        shown = region_panel(panel, rows, _gain_column(law, 0), _gain_column(law, 1), top)
        panel.set_xscale("log", base=2)
        panel.set_yscale("log", base=2)
        panel.set_xlabel(GAIN_PAIRS[law][0], fontsize=8)
        panel.set_ylabel(GAIN_PAIRS[law][1], fontsize=8)
        panel.set_title(f"{law}: {sum(bool(r['converged']) for r in rows)}/{len(rows)}",
                        fontsize=9)
    if shown is not None:
        figure.colorbar(shown, ax=list(panels), label="convergence time (s)")
    figure.savefig(path, dpi=90)


# -- the links ----------------------------------------------------------------------------

def final_slot_error(row: Row) -> float | None:
    """How far (m) a case's worst follower ended from its slot of the leader's true posture
    (on a perfect link, its own position error is that); None if the case diverged."""
    if row["diverged"] or row["blown_up"]:
        return None
    value = row["final_slot_error_m"]
    return float(row["final_position_error_m"] if value is None else value)


def _median_final(rows: Sequence[Row]) -> float | None:
    finals = [final_slot_error(r) for r in rows]
    known = [f for f in finals if f is not None]
    return float(np.median(known)) if known and len(known) == len(finals) else None


def _links_table(rows: Sequence[Row], column: str, shown: Callable[[float], str]
                 ) -> list[str]:
    values = _values(rows, column)
    lines = ["| law | prediction | " + " | ".join(shown(v) for v in values)
             + " |", "|---|---" + "|---" * len(values) + "|"]
    for law in LAW_ORDER:
        for kind in ("model", "none"):
            cells = []
            for value in values:
                here = _of(rows, controller=law, **{PREDICTION: kind, column: value})
                final = _median_final(here)
                cells.append("diverged" if final is None else _length(final))
            lines.append(f"| {law} | {kind} | " + " | ".join(cells) + " |")
    return lines


def _delay_ms(value: float) -> str:
    return f"{value * 1000:g} ms"


def _percent(value: float) -> str:
    return f"{value * 100:g} %"


def _prediction_effect(rows: Sequence[Row], column: str, value: float) -> list[str]:
    """Per law holding the formation, the final slot error with prediction and without at
    ``column`` = ``value``."""
    said = []
    for law in LAW_ORDER:
        on = _median_final(_of(rows, controller=law, **{PREDICTION: "model", column: value}))
        off = _median_final(_of(rows, controller=law, **{PREDICTION: "none", column: value}))
        if on is not None and off is not None:
            said.append(f"{law} {_length(on)} with prediction, {_length(off)} without")
    return said


def links_section(studies: dict[str, list[Row]]) -> list[str]:
    seeds = _values(studies["links_loss"], "links.posture.seed")
    lines = [
        "## Under delay and loss, with and without prediction", "",
        "Every follower's posture link delayed, or losing a share of the leader's postures "
        f"(independent loss, seeds {', '.join(str(int(s)) for s in seeds)}), with the leader "
        "predicted forward over a posture's age (`prediction: model`) and without (`none`), "
        "from the paper's follower postures: on the default circle (30 s), whose leader "
        "drives at constant inputs, so that a prediction holding them is exact, and on one "
        "eight of the figure-eight (40 s), whose inputs change. Under a link a controller's "
        "own error is against the posture it had, so the measure here is how far the worst "
        "follower ended from its slot of where the leader really was (the median over the "
        "seeds; \"diverged\": a follower blew up or passed the divergence distance).", ""]
    for scenario, (delay_study, loss_study) in LINK_STUDIES.items():
        delay, loss = studies[delay_study], studies[loss_study]
        delays, losses = _values(delay, DELAY), _values(loss, LOSS)
        lines += [
            f"### On {scenario}", "",
            "Delay:", "", *_links_table(delay, DELAY, _delay_ms), "",
            f"At {_delay_ms(delays[-1])}: "
            + "; ".join(_prediction_effect(delay, DELAY, delays[-1])) + ".", "",
            "Loss:", "", *_links_table(loss, LOSS, _percent), "",
            f"At {_percent(losses[-1])} lost: "
            + "; ".join(_prediction_effect(loss, LOSS, losses[-1])) + ".", ""]
    return [*lines, "![Final slot error under delay and loss](regions/links.png)", ""]


def links_figure(studies: dict[str, list[Row]], path: Path) -> None:
    """Final slot error against delay and loss, a row per scenario: a colour per law,
    dashed without prediction."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10.0, 3.4 * len(LINK_STUDIES)), layout="constrained")
    panels = figure.subplots(len(LINK_STUDIES), 2, squeeze=False)
    for row_panels, (scenario, pair) in zip(panels, LINK_STUDIES.items(), strict=True):
        for panel, study, (column, label, scale) in zip(row_panels, pair, (
                (DELAY, "posture delay (ms)", 1000.0), (LOSS, "postures lost (%)", 100.0)),
                                                        strict=True):
            rows = studies[study]
            values = _values(rows, column)
            for colour, law in zip(("C0", "C1", "C2", "C3"), LAW_ORDER, strict=True):
                for kind, style in (("model", "-"), ("none", "--")):
                    finals = [_median_final(_of(rows, controller=law,
                                                **{PREDICTION: kind, column: v}))
                              for v in values]
                    panel.plot([v * scale for v in values],
                               [np.nan if f is None else max(f, SMALLEST) for f in finals],
                               style, color=colour, marker="o", markersize=3,
                               label=f"{law}{'' if kind == 'model' else ', no prediction'}")
            panel.set_yscale("log")
            panel.set_ylim(bottom=SMALLEST / 2)
            panel.set_title(scenario, fontsize=9)
            panel.set_xlabel(label)
            panel.grid(True, which="both", alpha=0.3)
        row_panels[0].set_ylabel("final slot error (m)")
    panels[0, 1].legend(fontsize=7, loc="best")
    figure.savefig(path, dpi=90)


# -- the page -----------------------------------------------------------------------------

def summary(studies: dict[str, list[Row]]) -> list[str]:
    """Which laws converge from everywhere tried, which only locally, which nowhere."""
    start = studies["start"]
    reach = {law: (sum(bool(r["converged"]) for r in _of(start, controller=law)),
                   len(_of(start, controller=law))) for law in LAW_ORDER}
    everywhere = [law for law, (k, n) in reach.items() if k == n]
    local = [law for law, (k, n) in reach.items() if 0 < k < n]
    nowhere = [law for law, (k, _) in reach.items() if k == 0]
    lines = ["## What it says", ""]
    if everywhere:
        lines.append(f"- From everywhere tried: {', '.join(everywhere)}.")
    if local:
        lines.append("- Only locally: " + ", ".join(
            f"{law} ({reach[law][0]} of {reach[law][1]} starts)" for law in local) + ".")
    if nowhere:
        gains = {law: sum(bool(r["converged"]) for r in studies[f"gains_{law}"])
                 for law in nowhere}
        lines.append(f"- Nowhere: {', '.join(nowhere)}, at "
                     + ", ".join(f"{k} of its {len(studies[f'gains_{law}'])} gain pairs"
                                 for law, k in gains.items())
                     + " either" + (", and it diverges under every link tried" if all(
                         final_slot_error(r) is None for law in nowhere
                         for pair in LINK_STUDIES.values() for study in pair
                         for r in _of(studies[study], controller=law)) else "")
                     + ": the printed law fails from the "
                     "paper's own start, as its reference terms hold sec³ and sec⁴ of the "
                     "target's direction of travel, which a turning target carries through "
                     "±90° every half turn (docs/reproduction.md).")
    for scenario, pair in LINK_STUDIES.items():
        said = []
        for study, column, shown in zip(pair, (DELAY, LOSS), (_delay_ms, _percent),
                                        strict=True):
            rows = studies[study]
            worst = _values(rows, column)[-1]
            finals = {kind: [f for law in LAW_ORDER if (f := _median_final(_of(
                rows, controller=law, **{PREDICTION: kind, column: worst}))) is not None]
                for kind in ("model", "none")}
            if finals["model"] and finals["none"]:
                said.append(f"at {shown(worst)} {'delay' if column == DELAY else 'lost'} "
                            f"from {_length(max(finals['none']))} to "
                            f"{_length(max(finals['model']))}")
        if said:
            lines.append(f"- On {scenario}, prediction takes the worst final slot error of "
                         "the laws that hold the formation " + " and ".join(said) + ".")
    return [*lines, ""]


def page(studies: dict[str, list[Row]]) -> str:
    """docs/regions.md."""
    total = sum(len(rows) for rows in studies.values())
    lines = [
        "# Regions of attraction: where each law brings a follower to its slot", "",
        "Generated by `make regions` (`benchmarks/regions_study.py`; do not edit by hand). "
        f"Each study is a sweep spec in [regions/](regions/) ({len(studies)} specs, "
        f"{total} batch runs), rerun alone with `./fwds sweep docs/regions/<spec>.yaml --out "
        "DIR`; its rows are `docs/regions/<spec>.parquet`, and every number on this page is "
        "computed from them. A case converges when every follower's position error falls "
        "below the scenario's 0.05 m and stays there (metrics.json's definition), so "
        "follower2, which starts at the paper's posture in every case, must converge too. "
        "The laws at their default gains and references unless a study sweeps them; "
        "docs/controllers.md has the laws, docs/math.md why the printed one cannot work.", "",
        *summary(studies),
        *start_section(studies["start"]),
        *gains_section(studies),
        *links_section(studies),
    ]
    return "\n".join(lines).rstrip() + "\n"


def render(folder: Path, docs: Path) -> None:
    """The page and its figures from the Parquet files in ``folder``."""
    studies = load(folder)
    start_figure(studies["start"], folder / "start.png")
    gains_figure(studies, folder / "gains.png")
    links_figure(studies, folder / "links.png")
    (docs / "regions.md").write_text(page(studies), encoding="utf-8")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("docs"))
    parser.add_argument("--render", action="store_true",
                        help="redraw from <out>/regions/*.parquet, running nothing")
    args = parser.parse_args()
    folder = args.out / "regions"
    if not args.render:
        run_studies(folder, args.workers)
    render(folder, args.out)
    print(f"wrote {args.out / 'regions.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
