"""The reproduction document's Markdown: a pure function of its findings.

Numbers are printed at fixed precision, and a value that rounds to zero prints without a sign,
so the text is the same bytes whenever the runs are (the same pinned versions). Nothing here
is measured: every number comes from :class:`fwds_bringup.reproduction.facts.Findings` or
from the paper's own data (:mod:`fwds_bringup.reproduction.paper_data`). The document's text
and structure are the Jinja2 templates ``templates/reproduction.md.j2`` and
``templates/phrases.md.j2``; this module picks the rows and facts they show and gives them the
number formats as filters.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import jinja2

from fwds_bringup.analysis.report_page import markdown_table
from fwds_bringup.reproduction.facts import (
    EXPERIMENT,
    JAMMING,
    SIMULATION,
    ControllerRow,
    Findings,
    JamRow,
)
from fwds_bringup.reproduction.paper_data import STATED_SIMULATION_BEARING_DEG, Point
from fwds_bringup.scenario.scenario import gains_of
from fwds_kinematics.controllers import CLOSED_FORM_LAWS, ControllerName
from fwds_kinematics.follower import BLOW_UP_FACTOR
from fwds_kinematics.frame import SWITCH_WINDOW
from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Straight
from fwds_kinematics.state import ModelKind

COMMAND = "./fwds reproduce"
TEMPLATE = "reproduction.md.j2"


def num(value: float | None, digits: int = 2) -> str:
    """``value`` at ``digits`` decimals ("-" for None); never "-0.00"."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{round(value, digits) + 0.0:.{digits}f}"


def _num_filter(value: float | None, digits: int = 2) -> str:
    # The scenario's numbers may be numpy scalars; as floats they print the same.
    return num(None if value is None else float(value), digits)


def _deg(radians: float) -> str:
    return num(math.degrees(float(radians)), 2)


def _point(point: Point, digits: int = 2) -> str:
    return f"({num(point.x, digits)}, {num(point.y, digits)})"


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _gains(gains: Mapping[str, float] | Iterable[tuple[str, float]]) -> str:
    pairs = gains.items() if isinstance(gains, Mapping) else gains
    return ", ".join(f"{name} {value:g}" for name, value in pairs)


def _zip_strict(first: Iterable[Any], second: Iterable[Any]) -> list[tuple[Any, Any]]:
    return list(zip(first, second, strict=True))


def _table(headings: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    return "\n".join(markdown_table(headings, rows))


@functools.cache
def _environment() -> jinja2.Environment:
    """The document's environment, made on first use: Markdown (no autoescape), an undefined
    variable an error, and the whitespace as written (block tags' own lines dropped)."""
    environment = jinja2.Environment(
        loader=jinja2.PackageLoader("fwds_bringup.reproduction", "templates"),
        autoescape=False, undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
        trim_blocks=True, lstrip_blocks=True)
    environment.filters.update(num=_num_filter, deg=_deg, point=_point, gains=_gains,
                               gains_of=gains_of, zip_strict=_zip_strict,
                               g=lambda value: f"{value:g}")
    environment.tests.update(
        constant_inputs=lambda s: isinstance(s, ConstantInputs),
        circle=lambda s: isinstance(s, Circle),
        straight=lambda s: isinstance(s, Straight),
        figure_eight=lambda s: isinstance(s, FigureEight),
        infinite=math.isinf,
        conventional=lambda robot: robot.model is ModelKind.CONVENTIONAL)
    environment.globals["markdown_table"] = _table
    return environment


def controller_table(rows: Sequence[ControllerRow]) -> list[list[str]]:
    """The controller table's rows: one per controller and follower."""
    return [[f"`{r.controller}`" + (" (as stated)" if r.as_stated else ""), _gains(r.gains),
             num(r.duration), r.follower, _yes(r.converged), num(r.convergence_time),
             num(r.final_error, _error_digits(r)), num(r.rms_error, _error_digits(r)),
             num(r.blow_up_time), num(r.diverged_time)] for r in rows]


def _error_digits(row: ControllerRow) -> int:
    """Decimals of a row's errors: to the mm where the follower converged, to 0.1 m where it
    did not (those depend on the floating point's last bits, which differ between CPUs)."""
    return 3 if row.converged else 1


@dataclass(frozen=True)
class Outcome:
    """How a law did over its followers, for the template's ``outcome`` macro: the followers
    that converged and those that did not, those of the latter that came within the threshold
    without a blow-up, and the first blow-up's time (None without one)."""

    converged: tuple[ControllerRow, ...]
    missed: tuple[ControllerRow, ...]
    dipped: tuple[ControllerRow, ...]
    first_blow_up: float | None


def outcome(rows: Sequence[ControllerRow]) -> Outcome:
    """The :class:`Outcome` of ``rows`` (one law's followers)."""
    blown = [row.blow_up_time for row in rows if row.blow_up_time is not None]
    # Only without a blow-up: after one, when the error dips depends on the last bits.
    return Outcome(
        converged=tuple(row for row in rows if row.converged),
        missed=tuple(row for row in rows if not row.converged),
        dipped=tuple(row for row in rows if not row.converged and row.first_within is not None
                     and row.blow_up_time is None),
        first_blow_up=min(blown) if blown else None)


def _outcomes(rows: Sequence[ControllerRow]) -> dict[str, Outcome]:
    """Each law's outcome by name, and the scenario's own law's as ``as_stated``."""
    by_law = {name.value: outcome([row for row in rows if row.controller == name.value])
              for name in CLOSED_FORM_LAWS}
    return {**by_law, "as_stated": outcome([row for row in rows if row.as_stated])}


def _wrap_deg(angle: float) -> float:
    return (angle + 180.0) % 360.0 - 180.0


def _start_gaps(findings: Findings) -> dict[str, Any]:
    """How far apart each experiment follower's heading and its target's are at the start (deg),
    the chain frame's switch window (deg), and whether every gap is over twice the window."""
    gaps = [abs(_wrap_deg(h.target_heading - h.heading))
            for h in findings.experiment.start_headings]
    window = math.degrees(SWITCH_WINDOW)
    return {"gaps": gaps, "window": window, "singular": min(gaps) > 2.0 * window}


def _table1_rows(findings: Findings) -> list[list[str]]:
    return [[num(line.paper.time, 0), _point(line.paper.leader), _point(line.ours.leader, 3),
             num(line.leader_diff, 3), _point(line.paper.follower1),
             _point(line.ours.follower1, 3), num(line.follower1_diff, 3),
             _point(line.paper.follower2), _point(line.ours.follower2, 3),
             num(line.follower2_diff, 3)] for line in findings.experiment.lines]


def _jam_rows(rows: Sequence[JamRow]) -> list[list[str]]:
    return [[f"`{r.follower}`", r.model,
             num(r.jam_angle, 1) if r.model == ModelKind.CONVENTIONAL.value else "never",
             str(r.jam_events), num(r.jammed_time), num(r.first_jam), num(r.max_abs_phi),
             num(r.max_abs_yaw_rate, 3), num(r.convergence_time)] for r in rows]


def _jam(rows: Sequence[JamRow]) -> dict[str, Any]:
    """The first follower of each model (None if there is none) and, at the conventional
    one's jam angle, how much faster than the rear wheels its passive front wheel rolls."""
    conventional = next((r for r in rows if r.model == ModelKind.CONVENTIONAL.value), None)
    fwds = next((r for r in rows if r.model == ModelKind.FWDS.value), None)
    ratio = (None if conventional is None
             else 1.0 / math.cos(math.radians(conventional.jam_angle)))
    return {"conventional": conventional, "fwds": fwds, "wheel_ratio": ratio}


def render(findings: Findings) -> str:
    """The whole document."""
    experiment_paper = [row for row in findings.experiment_rows
                        if row.controller == ControllerName.PAPER.value]
    return _environment().get_template(TEMPLATE).render(
        f=findings, command=COMMAND, blow_up_factor=BLOW_UP_FACTOR,
        stated_bearing_deg=STATED_SIMULATION_BEARING_DEG,
        names={"simulation": SIMULATION, "experiment": EXPERIMENT, "jamming": JAMMING},
        scenarios={"simulation": findings.scenarios[SIMULATION],
                   "experiment": findings.scenarios[EXPERIMENT],
                   "jamming": findings.scenarios[JAMMING]},
        simulation=_outcomes(findings.simulation), experiment=_outcomes(findings.experiment_rows),
        simulation_rows=controller_table(findings.simulation),
        experiment_rows=controller_table(findings.experiment_rows),
        stated_rows=[row for row in findings.experiment_rows if row.as_stated],
        printed_law_duration=experiment_paper[0].duration, start_gaps=_start_gaps(findings),
        table1_rows=_table1_rows(findings), jam_rows=_jam_rows(findings.jamming),
        jam=_jam(findings.jamming))
