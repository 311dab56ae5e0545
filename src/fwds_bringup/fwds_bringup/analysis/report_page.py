"""The report page of ``fwds report``: DIR/report.html and DIR/report.md.

``report.html`` is self-contained (the PNGs embedded as base64 ``data:`` URIs, the style
inline), so the one file can be mailed; ``report.md`` links the same PNGs by relative path
(for a repository). Both hold a table of the bags (path, scenario, controllers, robots,
duration) and the metrics table: per bag, per follower, the numbers of its metrics.json
(:mod:`fwds_bringup.analysis.metrics`; times in s, lengths in m, |nu| in m/s, |omega| in rad/s,
|phi| in deg). The cells are chosen and formatted here; the pages' structure and text are the
Jinja2 templates in ``templates/`` (``report.html.j2``, ``report.md.j2``). HTML is autoescaped
(with :func:`html.escape`'s entities); Markdown text is escaped by :func:`_md_text` and
:func:`_md_code` (in the templates, the ``md_text`` and ``md_code`` filters).
"""

from __future__ import annotations

import base64
import functools
import html
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
from markupsafe import Markup

from fwds_bringup.analysis import figures

HTML_PAGE = "report.html"
MARKDOWN_PAGE = "report.md"
TITLE = "fwds report"

CAPTIONS = {
    figures.TRAJECTORIES: "Figure 4a: trajectories of the front points, with car footprints",
    figures.VELOCITIES: "Figure 4b: front-point speeds",
    figures.POSITION_ERROR: "Figure 4c: position error",
    figures.HEADING_ERROR: "Figure 4d: heading error",
    figures.STEERING: "Steering angles: ±90°, limits, saturation (shaded), frame switches "
                      "(vertical lines), jams (crosses)",
    figures.COMPARE_TRAJECTORIES: "Trajectories, one bag a panel",
    figures.COMPARE_POSITION_ERROR: "Position error of every follower of every bag",
    figures.COMPARE_HEADING_ERROR: "Heading error of every follower of every bag",
    figures.COMPARE_STEERING: "Steering angles, one bag a row",
}
"""Each figure file's caption on the page."""

METRIC_COLUMNS = (
    ("converged", "converged"),
    ("convergence_time_s", "t_conv (s)"),
    ("rms_position_error_m", "rms error (m)"),
    ("final_position_error_m", "final error (m)"),
    ("max_abs_nu", "max |nu| (m/s)"),
    ("max_abs_omega", "max |omega| (rad/s)"),
    ("max_abs_phi_deg", "max |phi| (deg)"),
    ("frame_switches", "frame switches"),
    ("saturation_time_s", "saturated (s)"),
    ("jam_events", "jams"),
    ("diverged", "diverged"),
)
"""The metrics table's columns after bag and follower: metrics.json key, heading."""

_BAG_HEADINGS = ("label", "bag", "scenario", "controllers", "robots", "duration (s)",
                 "samples", "threshold (m)", "note")


@dataclass(frozen=True)
class PageRun:
    """One bag on the page: its label, path, scenario name, controllers and robots (as the
    bag's scenario states them), metrics (metrics.json's dict), a note (e.g. truncated; ""
    if none) and its figures."""

    label: str
    bag: Path
    scenario: str
    controllers: str
    robots: str
    metrics: Mapping[str, Any]
    note: str
    figures: Sequence[Path]


@jinja2.pass_eval_context
def _escape_as_html_module(context: jinja2.nodes.EvalContext, value: object) -> object:
    """Autoescaped output with :func:`html.escape`'s entities (``&quot;``, ``&#x27;``), which
    the pages had before they were templates, rather than markupsafe's (``&#34;``, ``&#39;``)."""
    if context.autoescape and not hasattr(value, "__html__"):
        return Markup(html.escape(str(value)))
    return value


@functools.cache
def page_environment() -> jinja2.Environment:
    """The templates' environment, made on first use: autoescaped for HTML only, an undefined
    variable an error, and the whitespace as written (block tags' own lines dropped)."""
    environment = jinja2.Environment(
        loader=jinja2.PackageLoader("fwds_bringup.analysis", "templates"),
        autoescape=jinja2.select_autoescape(enabled_extensions=("html.j2",),
                                            default_for_string=False),
        undefined=jinja2.StrictUndefined, finalize=_escape_as_html_module,
        keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True)
    environment.filters.update(md_text=_md_text, md_code=_md_code)
    return environment


def _metric_headings() -> tuple[str, ...]:
    return ("bag", "follower", *(heading for _, heading in METRIC_COLUMNS))


def cell(value: object) -> str:
    """A metric as the table shows it: yes/no, an integer, 4 significant digits, or - (null)."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _bag_row(run: PageRun) -> tuple[str, ...]:
    m = run.metrics
    return (run.label, str(run.bag), run.scenario or "unknown", run.controllers, run.robots,
            cell(m["duration_s"]), cell(m["samples"]), cell(m["threshold_m"]), run.note)


def _metric_rows(runs: Sequence[PageRun]) -> list[tuple[str, str, list[tuple[str, str]]]]:
    """(label, follower, [(metrics key, cell)]) for every follower of every bag."""
    return [(run.label, name, [(key, cell(entry[key])) for key, _ in METRIC_COLUMNS])
            for run in runs for name, entry in run.metrics["followers"].items()]


def _figure_cells(paths: Sequence[Path], out_dir: Path,
                  images: Mapping[Path, bytes]) -> list[tuple[str, str]]:
    """(caption, base64 PNG) for each figure of the HTML page."""
    return [(_caption(path, out_dir), base64.b64encode(images[path]).decode("ascii"))
            for path in paths]


def html_page(runs: Sequence[PageRun], comparison: Sequence[Path], out_dir: Path,
              images: Mapping[Path, bytes]) -> str:
    """The self-contained HTML page; ``images`` holds every figure's PNG bytes by path, and
    figure paths are shown relative to ``out_dir``."""
    # Each cell is (text, data-key for scripts or "", left-aligned).
    bag_rows = [[(text, "", True) for text in _bag_row(run)] for run in runs]
    metric_rows = [[(label, "label", True), (name, "follower", True),
                    *((text, key, False) for key, text in cells)]
                   for label, name, cells in _metric_rows(runs)]
    return page_environment().get_template("report.html.j2").render(
        title=TITLE, bag_headings=_BAG_HEADINGS, bag_rows=bag_rows,
        metric_headings=_metric_headings(), metric_rows=metric_rows,
        sections=[(heading, _figure_cells(paths, out_dir, images))
                  for heading, paths in _sections(runs, comparison)])


def _caption(path: Path, out_dir: Path) -> str:
    return f"{CAPTIONS.get(path.name, path.stem)} ({path.relative_to(out_dir).as_posix()})"


def _md_text(text: str) -> str:
    """Text for a Markdown table cell: backslashes, pipes and line breaks escaped."""
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def _md_code(text: str) -> str:
    """A code span holding ``text`` verbatim (a fence longer than any backtick run in it)."""
    fence = "`" * (max((len(run) for run in re.findall("`+", text)), default=0) + 1)
    return f"{fence} {text} {fence}".replace("|", "\\|")


def markdown_table(headings: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """A Markdown table's lines: ``headings`` escaped, ``rows`` as given (already cell text)."""
    table = page_environment().get_template("markdown_table.md.j2").module
    text: str = table.markdown_table(headings, list(rows))  # type: ignore[attr-defined]
    return text.split("\n")


def _sections(runs: Sequence[PageRun], comparison: Sequence[Path]) -> list[tuple[str, list[Path]]]:
    """The pages' figure sections: the comparison (several bags), then each bag's figures (a
    bag reported without figures has no section)."""
    return ([("Comparison", list(comparison))] if comparison else []) + [
        (run.label, list(run.figures)) for run in runs if run.figures]


def markdown_page(runs: Sequence[PageRun], comparison: Sequence[Path], out_dir: Path) -> str:
    """The Markdown page: the same tables, and the figures by path relative to ``out_dir``."""
    bag_rows = [[_md_text(text) if i != 1 else _md_code(text)
                 for i, text in enumerate(_bag_row(run))] for run in runs]
    metric_rows = [[_md_text(label), _md_text(name), *(text for _, text in cells)]
                   for label, name, cells in _metric_rows(runs)]
    sections = [(heading, [(_caption(path, out_dir), path.relative_to(out_dir).as_posix())
                           for path in paths])
                for heading, paths in _sections(runs, comparison)]
    return page_environment().get_template("report.md.j2").render(
        title=TITLE, bag_headings=_BAG_HEADINGS, bag_rows=bag_rows,
        metric_headings=_metric_headings(), metric_rows=metric_rows, sections=sections)


def write_pages(runs: Sequence[PageRun], comparison: Sequence[Path], out_dir: Path) -> list[Path]:
    """Write ``report.html`` and ``report.md`` into ``out_dir``; returns their paths."""
    paths = [*comparison, *(path for run in runs for path in run.figures)]
    images = {path: path.read_bytes() for path in paths}
    page, markdown = out_dir / HTML_PAGE, out_dir / MARKDOWN_PAGE
    page.write_text(html_page(runs, comparison, out_dir, images), encoding="utf-8")
    markdown.write_text(markdown_page(runs, comparison, out_dir), encoding="utf-8")
    return [page, markdown]
