"""Controllers x scenarios: docs/controllers.md, the table behind the choice of default
controller.

Each shipped formation scenario is run with every controller at its default gains and
reference (and once more as the scenario file states it, where that is not one of those),
through the same path as ``fwds sim`` (the batch simulator with the scenario's links, a bag,
then metrics from the bag), and summarised per scenario and controller: converged (all
followers under the threshold to the end), the slowest follower's convergence time, peak |nu|
and |omega|, the worst follower's time saturated, frame switches and guarded samples, the
first blow-up. The page's "Why front_point" is worked out from those rows.

    ./fwds-env python benchmarks/controller_table.py [--scenarios a,b,...] [--jobs 2]
        [--no-publish]
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from performance_page import table

from fwds_bringup.analysis.metrics_model import Metrics
from fwds_bringup.analysis.pipeline import write_all
from fwds_bringup.scenario.scenario import Scenario, default_controller, gains_of, load_scenario
from fwds_bringup.scenario.shipped import resolve, shipped_names
from fwds_kinematics.batch import simulate
from fwds_kinematics.controllers import MPC_FALLBACK, ControllerName
from fwds_kinematics.follower import BLOW_UP_FACTOR, ControllerSpec

PAGE = Path(__file__).resolve().parents[1] / "docs" / "controllers.md"
COMMAND = "./fwds-env python benchmarks/controller_table.py"
SCENARIOS = ("paper_simulation", "paper_experiment", "circle_10m_5ms", "circle_1m",
             "straight_line", "figure_eight", "default", "delayed_link")
LEFT_OUT = {
    "jamming_comparison": "it puts a conventional car and an FWDS car on the same slot under "
                          "one law, to show the conventional car's jam: it compares cars, not "
                          "controllers",
}
"""Shipped scenarios not in the table, and why."""
AS_STATED = "as stated"
DEFAULT = ControllerName.FRONT_POINT
"""The law the page argues for."""
NEAR_S = 0.2
"""Seconds within which a convergence time counts as as fast as the fastest."""


def stated(scenario: Scenario) -> ControllerSpec | None:
    """The one controller every follower of ``scenario`` runs, None if they differ."""
    specs = {follower.controller for follower in scenario.formation.followers}
    return specs.pop() if len(specs) == 1 else None


def changes(spec: ControllerSpec) -> list[str]:
    """``spec``'s gains and reference where they are not its law's defaults."""
    default = default_controller(spec.name)
    own, defaults = gains_of(spec), gains_of(default)
    changed = [f"{name} {value:g}" for name, value in own.items() if value != defaults[name]]
    if spec.reference is not default.reference:
        changed.append(f"reference {spec.reference.value}")
    return changed


def stated_label(scenario: Scenario) -> str:
    """The "as stated" row's name: the law and the gains and reference that are not its
    defaults."""
    spec = stated(scenario)
    if spec is None:
        return f"{AS_STATED} (a law per follower)"
    return f"{AS_STATED} ({', '.join([spec.name.value, *changes(spec)])})"


def run(scenario_name: str, controller: str) -> Metrics:
    """Metrics of one scenario under one controller (or as its file states)."""
    scenario = load_scenario(resolve(scenario_name))
    if controller != AS_STATED:
        scenario = scenario.with_controller(default_controller(ControllerName(controller)))
    result = simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    with tempfile.TemporaryDirectory() as out:
        return write_all(scenario, result, Path(out), figures=False).metrics


@dataclass(frozen=True)
class Row:
    """One scenario under one controller, as the table shows it."""

    scenario: str
    law: ControllerName
    spec: ControllerSpec | None
    """The controller run (None: a law per follower, as the scenario states)."""
    label: str
    defaults: bool
    """At the law's default gains and reference (else: the scenario's own)."""
    converged: bool
    t_conv: float | None
    """The slowest follower's convergence time (s); None unless all converged."""
    nu: float | None
    """The largest |nu| of any follower (m/s); None if one was not finite."""
    omega: float | None
    saturated_s: float
    """The worst follower's time with a limit cutting a command (s)."""
    frame_switches: int
    """The worst follower's frame switches."""
    guarded: int
    """The worst follower's samples with a guard active."""
    blow_up_s: float | None
    """The first blow-up of any follower (s); None: none."""
    solve_ms: tuple[float, float] | None = None
    """The planner's: the worst follower's median and 99th-percentile solve (ms), wall time
    on this machine; None for the closed-form laws."""
    fallbacks: int | None = None
    """The planner's: its steps answered by the fallback law, over the followers."""


def _peak(values: list[float | None]) -> float | None:
    """The largest of ``values``; None if one is null (it was not finite)."""
    known = [value for value in values if value is not None]
    return max(known) if known and len(known) == len(values) else None


@dataclass(frozen=True)
class Case:
    """One run of the table: a scenario on a law at its defaults, or as the scenario states."""

    scenario: str
    spec: ControllerSpec | None
    label: str
    defaults: bool

    @property
    def law(self) -> ControllerName:
        return DEFAULT if self.spec is None else self.spec.name


def cases(scenario: Scenario) -> list[Case]:
    """``scenario``'s runs: as it states its controller where that is not a law's defaults,
    then every law at its defaults (named "(as stated)" where that is what it states)."""
    spec = stated(scenario)
    runs = []
    for law in ControllerName:
        default = default_controller(law)
        runs.append(Case(scenario.name, default, f"{law.value} (as stated)" if spec == default
                         else law.value, True))
    if spec is None or spec != default_controller(spec.name):
        runs.insert(0, Case(scenario.name, spec, stated_label(scenario), False))
    return runs


def row(case: Case, metrics: Metrics) -> Row:
    """The row of one run's metrics."""
    followers = list(metrics["followers"].values())
    converged = all(f["converged"] for f in followers)
    blow_ups = [t for f in followers if (t := f["first_blow_up_time_s"]) is not None]
    planners = [f["planner"] for f in followers if "planner" in f]
    solve_ms = (max(1e3 * (p["solve_time_p50_s"] or 0.0) for p in planners),
                max(1e3 * (p["solve_time_p99_s"] or 0.0) for p in planners)) if planners else None
    return Row(case.scenario, case.law, case.spec, case.label, case.defaults, converged,
               _peak([f["convergence_time_s"] for f in followers]) if converged else None,
               _peak([f["max_abs_nu"] for f in followers]),
               _peak([f["max_abs_omega"] for f in followers]),
               max(f["saturation_time_s"] for f in followers),
               max(f["frame_switches"] for f in followers),
               max(f["guarded_samples"] for f in followers),
               min(blow_ups) if blow_ups else None, solve_ms,
               sum(p["fallbacks"] for p in planners) if planners else None)


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def cells(r: Row) -> list[str]:
    """One row's cells, as the table header orders them."""
    return [r.scenario, r.label, "yes" if r.converged else "no", _number(r.t_conv),
            _number(r.nu), _number(r.omega), f"{r.saturated_s:.2f}", str(r.frame_switches),
            f"{r.guarded:,}", "no" if r.blow_up_s is None else f"at {r.blow_up_s:.2f} s",
            "-" if r.solve_ms is None else f"{r.solve_ms[0]:.1f} / {r.solve_ms[1]:.1f}",
            "-" if r.fallbacks is None else str(r.fallbacks)]


HEADER = ["scenario", "controller", "converged", "t_conv (s)", "max abs nu (m/s)",
          "max abs omega (rad/s)", "saturated (s)", "frame switches", "guarded samples",
          "blow-up", "solve p50 / p99 (ms)", "fallbacks"]


def _names(items: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``, each in backquotes."""
    quoted = [f"`{item}`" for item in items]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " and " + quoted[-1]


def _span(values: Sequence[float], form: Callable[[float], str], unit: str = "") -> str:
    """``lo``, or ``lo-hi``, each formatted by ``form``, then ``unit``."""
    lo, hi = form(min(values)), form(max(values))
    return (lo if lo == hi else f"{lo}-{hi}") + unit


def _s(value: float) -> str:
    return f"{value:.2f}"


def _times(values: Sequence[int], noun: str, nouns: str) -> str:
    """``no <noun>``, or ``lo-hi <nouns>``."""
    if not any(values):
        return f"no {noun}"
    return _span(values, lambda v: f"{v:,.0f}", f" {nouns}")


def _count(n: int, of: int) -> str:
    return f"all {of} scenarios" if n == of else f"{n} of the {of} scenarios"


def _t(r: Row) -> float:
    """A converged row's t_conv."""
    assert r.t_conv is not None
    return r.t_conv


class _Rows:
    """The table's rows at the laws' default gains, by scenario and law."""

    def __init__(self, rows: Sequence[Row]) -> None:
        self.all = rows
        self.scenarios = list(dict.fromkeys(r.scenario for r in rows))
        self.at = {(r.scenario, r.law): r for r in rows if r.defaults}
        self.laws = list(dict.fromkeys(r.law for r in rows if r.defaults))

    def of(self, law: ControllerName) -> list[Row]:
        """``law``'s rows, in the scenarios' order."""
        return [self.at[s, law] for s in self.scenarios if (s, law) in self.at]

    def beside(self, r: Row) -> list[Row]:
        """Every law's row of ``r``'s scenario."""
        return [o for o in self.at.values() if o.scenario == r.scenario]

    def stated(self, r: Row) -> Row | None:
        """The row of ``r``'s scenario on ``r``'s law at the scenario's own gains, if any."""
        return next((o for o in self.all if o.scenario == r.scenario and o.law is r.law
                     and not o.defaults), None)


def _saturation(rows: Sequence[Row]) -> str:
    """How long ``rows`` were saturated: never, or in how many and for how long at most."""
    saturated = [r for r in rows if r.saturated_s > 0.0]
    if not saturated:
        return "was never saturated"
    worst = max(saturated, key=lambda r: r.saturated_s)
    return (f"was saturated in {_count(len(saturated), len(rows))}, for up to "
            f"{_s(worst.saturated_s)} s (`{worst.scenario}`)")


def why(rows: Sequence[Row]) -> str:
    """The "Why front_point" paragraphs (the default, then the others), every figure in them
    from ``rows``."""
    table_ = _Rows(rows)
    mine = table_.of(DEFAULT)
    done = [r for r in mine if r.converged]
    others = [law.value for law in table_.laws if law is not DEFAULT
              and all(r.converged for r in table_.of(law))]
    failed = [r.scenario for r in mine if not r.converged]
    parts = [f"Why `{DEFAULT.value}`: at its default gains it converged in "
             f"{_count(len(done), len(mine))}"
             + (f" (as did {_names(others)})" if others else " (no other law did)")
             + (f", not in {_names(failed)}" if failed else "")]
    slower = []
    for r in done:
        best = min((o for o in table_.beside(r) if o.converged), key=_t)
        if _t(r) - _t(best) <= NEAR_S:
            continue
        text = (f"`{r.scenario}` ({_s(_t(r))} s against `{best.law.value}`'s "
                f"{_s(_t(best))} s")
        own = table_.stated(r)
        if own is not None and own.converged and own.spec is not None:
            text += (f"; the scenario's own gains, {' and '.join(changes(own.spec))}, bring "
                     f"it to {_s(_t(own))} s")
        slower.append(text + ")")
    parts.append(f". It was the fastest to converge, or within {NEAR_S:g} s of the fastest, in "
                 f"{_count(len(done) - len(slower), len(done))} it converged in"
                 + ("; not on " + " and ".join(slower) if slower else ""))
    smallest = [r for r in mine if r.nu is not None and all(
        o.nu is not None and r.nu <= o.nu for o in table_.beside(r))]
    blown = [r.scenario for r in mine if r.blow_up_s is not None]
    switches = _times([r.frame_switches for r in mine], "frame switch", "frame switches")
    guarded = _times([r.guarded for r in mine], "guarded sample", "guarded samples")
    parts.append(f". It had the smallest peak |nu| of the {len(table_.laws)} laws in "
                 f"{_count(len(smallest), len(mine))}, {_saturation(mine)}, "
                 + ("never blew up" if not blown else f"blew up on {_names(blown)}")
                 + f", and had {switches} and {guarded}")
    parts.append(". It needs no chained form, so it has no singularity at θ = ±90° (no frame "
                 "rotation) nor at φ = ±90°, which is exactly where the FWDS car's advantage "
                 "lies.")
    others_text = " ".join(_other(law, table_) for law in table_.laws if law is not DEFAULT)
    return "".join(parts) + (f"\n\n{others_text}" if others_text else "")


def _other(law: ControllerName, table_: _Rows) -> str:
    """What the table says of ``law`` against the default: where it failed, how much slower it
    was where both converged, its blow-ups, saturation and frame switches."""
    rows = table_.of(law)
    failed = [r.scenario for r in rows if not r.converged]
    pairs = [(r, mine) for r in rows
             if (mine := table_.at.get((r.scenario, DEFAULT))) is not None]
    ratios = [_t(r) / _t(mine) for r, mine in pairs
              if r.converged and mine.converged and _t(mine) > 0.0]
    longer = sum(1 for r, mine in pairs if r.saturated_s > mine.saturated_s)
    blown = [r.scenario for r in rows if r.blow_up_s is not None]
    text = f"`{law.value}` " + ("converged everywhere" if not failed
                                else "never converged" if len(failed) == len(rows)
                                else f"did not converge on {_names(failed)}")
    if ratios:
        text += (f"; {'it' if not failed else 'where it did, it'} took "
                 f"{_span(ratios, lambda v: f'{v:.2g}')} times `{DEFAULT.value}`'s time")
    if blown:
        text += "; it blew up " + ("on every scenario" if len(blown) == len(rows)
                                   else f"on {_names(blown)}")
    switches = _times([r.frame_switches for r in rows], "frame switch", "frame switches")
    text = (f"{text}; it was saturated longer than `{DEFAULT.value}` in "
            f"{_count(longer, len(pairs))} and had {switches}")
    solved = [r for r in rows if r.solve_ms is not None]
    if solved:
        fallbacks = sum(r.fallbacks or 0 for r in solved)
        text += (f"; its solves took {_span([r.solve_ms[0] for r in solved if r.solve_ms], _ms)}"
                 f" ms (median) and {_span([r.solve_ms[1] for r in solved if r.solve_ms], _ms)}"
                 " ms (99th percentile) on this machine, and "
                 + ("none fell back" if not fallbacks else
                    f"{fallbacks:,} steps fell back to `{MPC_FALLBACK.value}`"))
    return text + "."


def _ms(value: float) -> str:
    return f"{value:.1f}"


def page(rows: Sequence[Row], scenarios: Sequence[Scenario]) -> str:
    """docs/controllers.md."""
    thresholds = sorted({s.convergence_threshold for s in scenarios})
    stated_laws = {s.name: spec.name for s in scenarios if (spec := stated(s)) is not None}
    others = [name for name, law in stated_laws.items() if law is not DEFAULT]
    left_out = [f"`{name}` ({why_not})" for name, why_not in LEFT_OUT.items()
                if name not in stated_laws]
    lines = [
        "# Controllers and the default",
        "",
        f"This page is written by `{COMMAND}`; do not edit it by hand.",
        "",
        "Every scenario in the table states `" + DEFAULT.value + "`"
        + (" but " + ", ".join(f"`{name}` (`{stated_laws[name].value}`)" for name in others)
           if others else "") + ".",
        "Each scenario is run, batch (`fwds sim`'s path: the simulator with the scenario's "
        "links, a bag, the metrics from the bag), with every controller at its default gains "
        "and reference, and once more as the scenario file states it where that is not one of "
        "them (a row \"(as stated)\" is both). Converged: every follower within "
        + " / ".join(f"{t * 100:g} cm" for t in thresholds)
        + " of its slot from t_conv to the end; t_conv the slowest follower's; the peaks the "
        "largest of any follower (\"-\": not finite); saturated, frame switches and guarded "
        "samples the worst follower's; blow-up: a raw command not finite or over "
        f"{BLOW_UP_FACTOR:g} times its limit.",
        "",
        table(HEADER, [cells(r) for r in rows]),
        "",
        why(rows),
    ]
    if left_out:
        lines += ["", "Not in the table: " + "; ".join(left_out) + "."]
    return "\n".join(lines) + "\n"


def main() -> None:
    """Run every pair, print the page, and write it unless ``--no-publish``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--no-publish", action="store_true",
                        help=f"print the page, do not write {PAGE.name}")
    args = parser.parse_args()
    names = args.scenarios.split(",")
    unlisted = set(shipped_names()) - set(SCENARIOS) - set(LEFT_OUT)
    if unlisted:
        print(f"note: shipped scenarios in neither SCENARIOS nor LEFT_OUT: {sorted(unlisted)}")
    scenarios = [load_scenario(resolve(name)) for name in names]
    runs = [case for scenario in scenarios for case in cases(scenario)]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(pool.map(run, [c.scenario for c in runs],
                                [c.law.value if c.defaults else AS_STATED for c in runs]))
    rows = [row(case, metrics) for case, metrics in zip(runs, results, strict=True)]
    text = page(rows, scenarios)
    print(text)
    if not args.no_publish:
        PAGE.write_text(text, encoding="utf-8")
        print(f"wrote {PAGE}")


if __name__ == "__main__":
    main()
