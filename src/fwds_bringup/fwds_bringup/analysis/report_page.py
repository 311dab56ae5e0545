"""The report page of ``fwds report``: DIR/report.html and DIR/report.md.

``report.html`` is self-contained (the PNGs embedded as base64 ``data:`` URIs, the style
inline), so the one file can be mailed; ``report.md`` links the same PNGs by relative path
(for a repository). Both hold a table of the bags (path, scenario, controllers, robots,
duration) and the metrics table: per bag, per follower, the numbers of its metrics.json
(:mod:`fwds_bringup.analysis.metrics`; times in s, lengths in m, |nu| in m/s, |omega| in rad/s,
|phi| in deg). Pages are built as strings by pure functions; text is escaped (``html.escape``
for HTML, pipes and code spans for Markdown).
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
_STYLE = """body { font-family: sans-serif; margin: 2em; max-width: 80em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
th { background: #eee; } td.text { text-align: left; }
figure { display: inline-block; margin: 0.5em; } img { max-width: 40em; }
figcaption { font-size: 0.85em; color: #444; }"""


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


def _img(png: bytes, caption: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    text = html.escape(caption)
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{text}">'
            f"<figcaption>{text}</figcaption></figure>")


def _td(text: str, key: str, left: bool) -> str:
    """A cell; ``key`` (the metrics.json key, if any) goes in ``data-key`` for scripts."""
    attributes = (' class="text"' if left else "") + (
        f' data-key="{html.escape(key)}"' if key else "")
    return f"<td{attributes}>{html.escape(text)}</td>"


def _html_table(headings: Sequence[str], rows: Sequence[Sequence[tuple[str, str, bool]]],
                css: str) -> list[str]:
    """A table; each cell is (text, data-key, left-aligned)."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headings)
    return [f'<table class="{css}"><thead><tr>{head}</tr></thead><tbody>',
            *(f"<tr>{''.join(_td(*cell_) for cell_ in row)}</tr>" for row in rows),
            "</tbody></table>"]


def html_page(runs: Sequence[PageRun], comparison: Sequence[Path], out_dir: Path,
              images: Mapping[Path, bytes]) -> str:
    """The self-contained HTML page; ``images`` holds every figure's PNG bytes by path, and
    figure paths are shown relative to ``out_dir``."""
    bag_rows = [[(text, "", True) for text in _bag_row(run)] for run in runs]
    metric_rows = [[(label, "label", True), (name, "follower", True),
                    *((text, key, False) for key, text in cells)]
                   for label, name, cells in _metric_rows(runs)]
    body = [f"<h1>{html.escape(TITLE)}</h1>", "<h2>Bags</h2>",
            *_html_table(_BAG_HEADINGS, bag_rows, "bags"), "<h2>Metrics</h2>",
            *_html_table(("bag", "follower", *(h for _, h in METRIC_COLUMNS)), metric_rows,
                         "metrics")]
    for heading, paths in _sections(runs, comparison):
        body.append(f"<h2>{html.escape(heading)}</h2>")
        body += [_img(images[path], _caption(path, out_dir)) for path in paths]
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        f"<title>{html.escape(TITLE)}</title>", f"<style>\n{_STYLE}\n</style>", "</head>",
        "<body>", *body, "</body>", "</html>", ""])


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
    lines = ["| " + " | ".join(_md_text(h) for h in headings) + " |",
             "|" + "---|" * len(headings)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _sections(runs: Sequence[PageRun], comparison: Sequence[Path]) -> list[tuple[str, list[Path]]]:
    """The pages' figure sections: the comparison (several bags), then each bag's figures."""
    return ([("Comparison", list(comparison))] if comparison else []) + [
        (run.label, list(run.figures)) for run in runs]


def markdown_page(runs: Sequence[PageRun], comparison: Sequence[Path], out_dir: Path) -> str:
    """The Markdown page: the same tables, and the figures by path relative to ``out_dir``."""
    bag_rows = [[_md_text(text) if i != 1 else _md_code(text)
                 for i, text in enumerate(_bag_row(run))] for run in runs]
    metric_rows = [[_md_text(label), _md_text(name), *(text for _, text in cells)]
                   for label, name, cells in _metric_rows(runs)]
    lines = [f"# {TITLE}", "", "## Bags", "", *markdown_table(_BAG_HEADINGS, bag_rows), "",
             "## Metrics", "",
             *markdown_table(("bag", "follower", *(h for _, h in METRIC_COLUMNS)), metric_rows)]
    for heading, paths in _sections(runs, comparison):
        lines += ["", f"## {_md_text(heading)}", ""]
        lines += [f"![{_md_text(_caption(path, out_dir))}]"
                  f"(<{path.relative_to(out_dir).as_posix()}>)" for path in paths]
    return "\n".join(lines) + "\n"


def write_pages(runs: Sequence[PageRun], comparison: Sequence[Path], out_dir: Path) -> list[Path]:
    """Write ``report.html`` and ``report.md`` into ``out_dir``; returns their paths."""
    paths = [*comparison, *(path for run in runs for path in run.figures)]
    images = {path: path.read_bytes() for path in paths}
    page, markdown = out_dir / HTML_PAGE, out_dir / MARKDOWN_PAGE
    page.write_text(html_page(runs, comparison, out_dir, images), encoding="utf-8")
    markdown.write_text(markdown_page(runs, comparison, out_dir), encoding="utf-8")
    return [page, markdown]
