"""``fwds scenarios``: every shipped scenario, with the first sentence of its description."""

from __future__ import annotations

import pytest

from fwds_bringup.cli import EXIT_OK, main
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve, shipped_names
from fwds_bringup.verbs.scenarios import summary


def _listing(capsys: pytest.CaptureFixture[str]) -> list[str]:
    assert main(["scenarios"]) == EXIT_OK
    return capsys.readouterr().out.splitlines()


def test_every_shipped_scenario_is_listed_with_a_non_empty_description(
    capsys: pytest.CaptureFixture[str]
) -> None:
    lines = _listing(capsys)
    assert [line.split()[0] for line in lines] == shipped_names()
    for line, name in zip(lines, shipped_names(), strict=True):
        description = line.removeprefix(name).strip()
        assert description
        first_words = " ".join(load_scenario(resolve(name)).description.split()[:3])
        assert description.startswith(first_words)


def test_the_descriptions_start_in_one_column_and_lines_fit_the_terminal(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "80")
    lines = _listing(capsys)
    starts = {len(line) - len(line.removeprefix(line.split()[0]).lstrip()) for line in lines}
    assert starts == {max(map(len, shipped_names())) + 2}
    assert max(map(len, lines)) <= 80


def test_the_summary_is_the_first_sentence_on_one_line() -> None:
    text = "A tight 1 m circle\n  at 0.3 m/s (21 s a lap). Followers 0.4 m behind.\n"
    assert summary(text, 100) == "A tight 1 m circle at 0.3 m/s (21 s a lap)."


def test_a_long_first_sentence_is_cut_at_a_word_and_marked() -> None:
    cut = summary("The leader drives straight at 1 m/s; the followers converge behind.", 40)
    assert cut == "The leader drives straight at 1 m/s..."
    assert len(cut) <= 40


def test_a_scenario_without_a_description_has_an_empty_summary() -> None:
    assert summary("", 80) == ""
