"""A sweep's figures and page, from its Parquet alone (``fwds sweep report DIR``; ``fwds
sweep`` draws them as it ends).

For every pair of numeric axes, a map per controller of each case's convergence time, the
cases that did not converge marked with a cross and those that could not run with a dot: the
region of attraction (``map_<x>__<y>.png``). For each numeric axis, per controller, the
median convergence time against it with the range over the other axes shaded, and the share
of cases converged (``curve_<x>.png``). ``DIR/report.html`` holds a table per controller
(cases, converged, failed, convergence time) and the figures, self-contained (the PNGs
embedded), as ``fwds report``'s page is.
"""

from __future__ import annotations

import base64
import itertools
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fwds_bringup.analysis.report_page import page_environment
from fwds_bringup.sweep.rows import OUTCOMES

PAGE = "report.html"
TEMPLATE = "sweep_report.html.j2"
NOT_AXES = ("case", "controller", *OUTCOMES)


def _rows(results: Path) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    return list(pq.read_table(results).to_pylist())


def _axes(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The numeric axes: the columns besides the case's own and its outcome."""
    if not rows:
        return []
    return [name for name, value in rows[0].items() if name not in NOT_AXES
            and isinstance(value, int | float) and not isinstance(value, bool)]


def _slug(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", path).strip("_")


def _controllers(rows: Sequence[dict[str, Any]]) -> list[str]:
    return list(dict.fromkeys(str(r["controller"]) for r in rows))


def _name(law: str) -> str:
    """A controller as the figures name it (empty: each follower on the scenario's own)."""
    return law or "the scenario's laws"


def region_panel(panel: Any, rows: Sequence[dict[str, Any]], x: str, y: str, top: float
                 ) -> Any:
    """On ``panel`` (a matplotlib Axes), ``rows``' convergence times over ``x`` and ``y``,
    coloured up to ``top`` (s), a cross where a case did not converge, a dot where it could
    not run; the colour mapping, for a colour bar."""
    good = [r for r in rows if r["converged"]]
    bad = [r for r in rows if r["error"] is None and not r["converged"]]
    broken = [r for r in rows if r["error"] is not None]
    shown = panel.scatter([r[x] for r in good], [r[y] for r in good],
                          c=[r["convergence_time_s"] for r in good], cmap="viridis",
                          vmin=0.0, vmax=top, s=18)
    panel.scatter([r[x] for r in bad], [r[y] for r in bad], marker="x", color="tab:red", s=18,
                  label="did not converge")
    panel.scatter([r[x] for r in broken], [r[y] for r in broken], marker=".", color="0.5",
                  s=12, label="could not run")
    panel.grid(alpha=0.3)
    return shown


def latest_convergence(rows: Sequence[dict[str, Any]]) -> float:
    """The latest convergence time (s) of ``rows`` (1 if none converged): a colour scale's
    top."""
    return max((r["convergence_time_s"] for r in rows if r["convergence_time_s"] is not None),
               default=1.0)


def region_map(rows: Sequence[dict[str, Any]], x: str, y: str, out: Path) -> Path:
    """Per controller, convergence time over the ``x``-``y`` plane (see the module)."""
    from matplotlib.figure import Figure

    laws = _controllers(rows)
    top = latest_convergence(rows)
    figure = Figure(figsize=(3.6 * len(laws) + 1.2, 3.4), layout="constrained")
    panels = figure.subplots(1, len(laws), sharex=True, sharey=True, squeeze=False)[0]
    shown = None
    for panel, law in zip(panels, laws, strict=True):
        mine = [r for r in rows if r["controller"] == law]
        shown = region_panel(panel, mine, x, y, top)
        converged = sum(bool(r["converged"]) for r in mine)
        panel.set_title(f"{_name(law)}: {converged} of {len(mine)} converged", fontsize=9)
        panel.set_xlabel(x, fontsize=8)
    panels[0].set_ylabel(y, fontsize=8)
    if any(not r["converged"] for r in rows):
        panels[-1].legend(fontsize=7, loc="best")
    if shown is not None:
        figure.colorbar(shown, ax=list(panels), label="convergence time (s)")
    path = out / f"map_{_slug(x)}__{_slug(y)}.png"
    figure.savefig(path, dpi=110)
    return path


def axis_curves(rows: Sequence[dict[str, Any]], x: str, out: Path) -> Path:
    """Per controller, convergence time against ``x``: the median over the other axes, their
    range shaded, and the share converged (see the module)."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7.0, 5.0), layout="constrained")
    times, shares = figure.subplots(2, 1, sharex=True)
    for law in _controllers(rows):
        mine = [r for r in rows if r["controller"] == law and r["error"] is None]
        values = sorted({r[x] for r in mine})
        med, low, high, share = [], [], [], []
        for value in values:
            here = [r for r in mine if r[x] == value]
            converged = [r["convergence_time_s"] for r in here if r["converged"]]
            med.append(np.median(converged) if converged else np.nan)
            low.append(min(converged) if converged else np.nan)
            high.append(max(converged) if converged else np.nan)
            share.append(len(converged) / len(here))
        (line,) = times.plot(values, med, marker=".", label=_name(law))
        times.fill_between(values, low, high, color=line.get_color(), alpha=0.2)
        shares.plot(values, share, marker=".", color=line.get_color())
    times.set_ylabel("convergence time (s)")
    times.legend(fontsize=8)
    times.grid(alpha=0.3)
    shares.set_ylabel("share converged")
    shares.set_ylim(-0.05, 1.05)
    shares.set_xlabel(x)
    shares.grid(alpha=0.3)
    path = out / f"curve_{_slug(x)}.png"
    figure.savefig(path, dpi=110)
    return path


def _summary(rows: Sequence[dict[str, Any]]) -> list[list[str]]:
    table = []
    for law in _controllers(rows):
        mine = [r for r in rows if r["controller"] == law]
        times = [r["convergence_time_s"] for r in mine if r["converged"]]
        table.append([_name(law), str(len(mine)), str(sum(bool(r["converged"]) for r in mine)),
                      str(sum(r["error"] is not None for r in mine)),
                      f"{np.median(times):.2f}" if times else "-",
                      f"{max(times):.2f}" if times else "-"])
    return table


def draw(folder: Path) -> list[Path]:
    """The figures and ``report.html`` of the sweep in ``folder``, from its Parquet."""
    from fwds_bringup.sweep.runner import RESULTS

    rows = _rows(folder / RESULTS)
    axes = _axes(rows)
    figures = [region_map(rows, x, y, folder) for x, y in itertools.combinations(axes, 2)]
    figures += [axis_curves(rows, x, folder) for x in axes]
    headings = ["controller", "cases", "converged", "could not run", "median t_conv (s)",
                "latest t_conv (s)"]
    # Each cell is (text, data-key or "", left-aligned): the controller's name left.
    summary = [[(text, "", i == 0) for i, text in enumerate(row)] for row in _summary(rows)]
    page = page_environment().get_template(TEMPLATE).render(
        title="fwds sweep", cases=len(rows), axes=", ".join(axes) or "no axis",
        headings=headings, rows=summary,
        figures=[(path.name, base64.b64encode(path.read_bytes()).decode("ascii"))
                 for path in figures])
    (folder / PAGE).write_text(page, encoding="utf-8")
    return [*figures, folder / PAGE]
