"""The reproduction document's templates, phrase by phrase, without running the reproduction
(test_reproduction.py checks the whole page against docs/reproduction.md)."""

# The phrases hold the paper's Greek symbols.
# ruff: noqa: RUF001

from __future__ import annotations

from typing import Any

import jinja2
import pytest

from fwds_bringup.reproduction import text
from fwds_bringup.reproduction.facts import JAMMING, ControllerRow
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Straight, Turn


def _phrases() -> Any:
    """phrases.md.j2's macros, callable from Python."""
    return text._environment().get_template("phrases.md.j2").module


def _row(follower: str, converged: bool, *, first_within: float | None = None,
         blow_up: float | None = None) -> ControllerRow:
    return ControllerRow(
        controller="cascade", as_stated=False, gains=(("k0", 1.0),), duration=30.0,
        follower=follower, converged=converged, convergence_time=2.5 if converged else None,
        final_error=0.0, rms_error=0.1, first_within=first_within, blow_up_time=blow_up,
        diverged_time=None)


def test_a_law_that_converges_everywhere_reads_as_each_followers_time() -> None:
    rows = [_row("f1", True), _row("f2", True, blow_up=0.004)]
    assert _phrases().outcome(text.outcome(rows)) == (
        "converges (`f1` in 2.50 s, `f2` in 2.50 s), after a blow-up at 0.00 s")


def test_a_law_that_converges_for_some_names_the_others_and_their_near_misses() -> None:
    rows = [_row("f1", True), _row("f2", False, first_within=3.271), _row("f3", False)]
    assert _phrases().outcome(text.outcome(rows)) == (
        "converges for `f1` in 2.50 s but not for `f2` and `f3` (`f2` came within the threshold "
        "at 3.27 s but did not stay)")


def test_a_near_miss_after_a_blow_up_is_not_told() -> None:
    rows = [_row("f1", False, first_within=1.0, blow_up=5.4199), _row("f2", False)]
    assert _phrases().outcome(text.outcome(rows)) == (
        "does not converge, its commands blowing up first at 5.42 s")


@pytest.mark.parametrize(("segment", "phrase"), [
    (ConstantInputs(0.05081, -0.0), "constant inputs ν = 0.0508 m/s, ω = 0.0000 rad/s"),
    (Circle(0.5, 1.2, Turn.RIGHT, 10.0), "a right circle of radius 1.20 m at 0.50 m/s for "
                                         "10.00 s"),
    (Straight(0.2), "straight on at 0.20 m/s"),
    (FigureEight(0.4, 20.0, 40.0), "a figure-eight at 0.40 m/s, 20.00 s an eight for 40.00 s"),
])
def test_a_leader_segment_reads_with_its_duration_only_when_it_ends(
        segment: object, phrase: str) -> None:
    assert _phrases().segment(segment) == phrase


def test_the_set_up_is_a_bullet_for_the_leader_each_follower_and_the_timing() -> None:
    scenario = load_scenario(resolve(JAMMING))
    lines = _phrases().setup(scenario).split("\n")
    followers = scenario.formation.followers
    assert len(lines) == 2 + len(followers)
    assert all(line.startswith("- ") for line in lines)
    assert lines[0].startswith(f"- leader `{scenario.formation.leader.name}` (")
    for line, spec in zip(lines[1:-1], followers, strict=True):
        assert line.startswith(f"- follower `{spec.name}` ({spec.robot.model.value}, d = ")
        # Only a conventional car jams.
        assert ("jams past" in line) == (spec.robot.model.value == "conventional")
    assert lines[-1].endswith(" m.")


def test_the_document_template_without_its_findings_fails_instead_of_printing_nothing() -> None:
    with pytest.raises(jinja2.UndefinedError):
        text._environment().get_template(text.TEMPLATE).render(command=text.COMMAND)
