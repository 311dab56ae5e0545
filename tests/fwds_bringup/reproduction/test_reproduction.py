"""``fwds reproduce``: the checked-in docs/reproduction.md is what the command makes, and what it
states holds in the runs it made (computed from their data, not read back from the text)."""

from __future__ import annotations

import difflib
import math
import re
from pathlib import Path

import numpy as np
import pytest

from fwds_bringup.analysis.metrics import convergence_index
from fwds_bringup.cli import EXIT_BAD_INPUT, build_parser, main
from fwds_bringup.reproduction.facts import (
    EXPERIMENT,
    JAMMING,
    SIMULATION,
    Run,
    as_stated,
    fit_circle,
    law_run,
    runs_of,
)
from fwds_bringup.reproduction.paper_data import TABLE1
from fwds_bringup.reproduction.runner import DOCUMENT, FIGURE_DIR, PRINTED_LAW_BOUND_S, Reproduction
from fwds_bringup.reproduction.runner import reproduce as regenerate
from fwds_bringup.reproduction.text import num, render
from fwds_kinematics.controllers import CLOSED_FORM_LAWS, ControllerName
from fwds_kinematics.state import ModelKind

DOCS = Path(__file__).resolve().parents[3] / "docs"
LEADER_BOUND_M = 0.10
"""Our leader's distance from every Table 1 leader position stays under this (m): measured
0.082 m at T = 60 s (the table's points lie up to 0.087 m off their own best circle)."""
_LINK = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Reproduction]:
    """One regeneration into a temporary DOCS directory (about a minute on two cores): the
    tests that take it are marked slow."""
    out = tmp_path_factory.mktemp("docs")
    return out, regenerate(out)


def _links(markdown: str) -> list[str]:
    return _LINK.findall(markdown)


def _converged(run: Run) -> list[bool]:
    threshold = run.scenario.convergence_threshold
    return [convergence_index(series.position_error, threshold) is not None
            for series in run.data.followers.values()]


@pytest.mark.slow
def test_the_checked_in_document_is_what_the_command_makes(
        made: tuple[Path, Reproduction]) -> None:
    out, reproduction = made
    written = (out / DOCUMENT).read_text(encoding="utf-8")
    assert written == reproduction.markdown
    checked_in = (DOCS / DOCUMENT).read_text(encoding="utf-8")
    diff = "".join(difflib.unified_diff(checked_in.splitlines(True), written.splitlines(True),
                                        "docs/reproduction.md", "regenerated", n=1))
    assert checked_in == written, f"docs/reproduction.md is stale: run `make reproduction`\n{diff}"


@pytest.mark.slow
def test_the_markdown_is_a_function_of_the_findings_alone(
        made: tuple[Path, Reproduction]) -> None:
    _, reproduction = made
    assert render(reproduction.findings) == reproduction.markdown


@pytest.mark.slow
def test_every_figure_the_document_links_exists_in_both_places(
        made: tuple[Path, Reproduction]) -> None:
    out, reproduction = made
    links = _links(reproduction.markdown)
    assert links == list(reproduction.findings.figures.all())
    for link in links:
        assert link.startswith(f"{FIGURE_DIR}/") and link.endswith(".png")
        assert (out / link).is_file(), f"regenerated {link} is missing"
        assert (DOCS / link).is_file(), f"docs/{link} is missing: run `make reproduction`"
    made_pngs = sorted(str(p.relative_to(out)) for p in (out / FIGURE_DIR).rglob("*.png"))
    assert made_pngs == sorted(links)


@pytest.mark.slow
def test_the_conventional_follower_jams_and_the_fwds_follower_does_not(
        made: tuple[Path, Reproduction]) -> None:
    run = as_stated(made[1].runs, JAMMING)
    jams = {spec.robot.model: int(run.data.robots[spec.name].car.jam_events[-1])
            for spec in run.scenario.formation.followers}
    assert jams[ModelKind.CONVENTIONAL] >= 1
    assert jams[ModelKind.FWDS] == 0
    for spec in run.scenario.formation.followers:
        # Both steer up to the conventional car's jam angle: the task needs it.
        reached = np.max(np.abs(run.data.robots[spec.name].phi))
        assert reached >= spec.robot.limits.jam_angle
    assert "**The conventional car jams near ±90°, the FWDS car does not.**" in made[1].markdown


@pytest.mark.slow
def test_the_printed_law_fails_on_the_paper_simulation_while_front_point_converges(
        made: tuple[Path, Reproduction]) -> None:
    runs = made[1].runs
    assert not any(_converged(law_run(runs, SIMULATION, ControllerName.PAPER)))
    assert all(_converged(law_run(runs, SIMULATION, ControllerName.FRONT_POINT)))


@pytest.mark.slow
def test_the_printed_law_runs_for_no_longer_than_its_bound(
        made: tuple[Path, Reproduction]) -> None:
    for scenario in (SIMULATION, EXPERIMENT):
        run = law_run(made[1].runs, scenario, ControllerName.PAPER)
        leader = run.data.robots[run.data.leader]
        assert leader.time[-1] <= PRINTED_LAW_BOUND_S + 1e-9


@pytest.mark.slow
def test_our_leader_passes_within_10_cm_of_every_table1_leader_position(
        made: tuple[Path, Reproduction]) -> None:
    run = as_stated(made[1].runs, EXPERIMENT)
    leader = run.data.robots[run.data.leader]
    times = np.array([row.time for row in TABLE1])
    gaps = np.hypot(np.interp(times, leader.time, leader.x) - [r.leader.x for r in TABLE1],
                    np.interp(times, leader.time, leader.y) - [r.leader.y for r in TABLE1])
    assert leader.time[-1] >= times[-1]
    assert np.max(gaps) < LEADER_BOUND_M
    assert f"largest difference {num(float(np.max(gaps)), 3)} m" in made[1].markdown


@pytest.mark.slow
def test_the_table1_rows_in_the_text_are_the_papers_numbers(
        made: tuple[Path, Reproduction]) -> None:
    markdown = made[1].markdown
    section = markdown[markdown.index("| T (s) |"):]
    rows = [line for line in section.splitlines() if line.startswith("| ")][1:len(TABLE1) + 1]
    pair = re.compile(r"\((-?\d+\.\d+), (-?\d+\.\d+)\)")
    assert len(rows) == len(TABLE1)
    for line, row in zip(rows, TABLE1, strict=True):
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        assert float(cells[0]) == row.time
        for cell, point in ((cells[1], row.leader), (cells[4], row.follower1),
                            (cells[7], row.follower2)):
            match = pair.fullmatch(cell)
            assert match is not None, cell
            assert (float(match[1]), float(match[2])) == (point.x, point.y)


@pytest.mark.slow
def test_every_law_is_compared_on_the_simulation_and_the_experiment(
        made: tuple[Path, Reproduction]) -> None:
    for scenario in (SIMULATION, EXPERIMENT):
        laws = {run.scenario.formation.followers[0].controller.name
                for run in runs_of(made[1].runs, scenario)}
        assert laws == set(CLOSED_FORM_LAWS)


def test_a_circle_fit_recovers_a_clockwise_circle_and_its_lap() -> None:
    time = np.linspace(0.0, 40.0, 9)
    angle = 0.3 - 0.1 * time
    fit = fit_circle(time, 1.0 + 3.0 * np.cos(angle), -2.0 + 3.0 * np.sin(angle))
    assert math.isclose(fit.centre.x, 1.0, abs_tol=1e-9)
    assert math.isclose(fit.centre.y, -2.0, abs_tol=1e-9)
    assert math.isclose(fit.radius, 3.0, rel_tol=1e-9)
    assert math.isclose(fit.lap_time, 2.0 * math.pi / 0.1, rel_tol=1e-9)
    assert math.isclose(fit.speed, 0.3, rel_tol=1e-9)
    assert fit.clockwise
    assert fit.max_residual < 1e-9


def test_numbers_print_at_fixed_precision_without_a_negative_zero() -> None:
    assert num(-0.0004, 3) == "0.000"
    assert num(-0.0006, 3) == "-0.001"
    assert num(2.0) == "2.00"
    assert num(None) == "-"
    assert num(float("nan")) == "-"


def test_reproduce_without_out_outside_the_repository_exits_2_asking_for_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    assert build_parser().parse_args(["reproduce"]).out is None  # docs, at the root only
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce"]) == EXIT_BAD_INPUT
    assert "--out" in capsys.readouterr().err
    assert not (tmp_path / "docs").exists()


def test_reproduce_into_a_file_exits_2_naming_it(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "not_a_directory"
    target.write_text("")
    assert main(["reproduce", "--out", str(target)]) == EXIT_BAD_INPUT
    error = capsys.readouterr().err
    assert str(target) in error and "--out" in error
