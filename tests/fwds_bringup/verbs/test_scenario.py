"""``fwds scenario list``: every shipped scenario, with the first sentence of its description
(and ``fwds scenarios``, its old name, saying so); ``fwds scenario show``: a scenario's file;
``fwds scenario new``'s default spacing."""

from __future__ import annotations

from pathlib import Path

import pytest

from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from fwds_bringup.scenario import generate
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve, shipped_names
from fwds_bringup.verbs.scenario import DEFAULT_SPACING, summary


def _listing(capsys: pytest.CaptureFixture[str]) -> list[str]:
    assert main(["scenario", "list"]) == EXIT_OK
    return capsys.readouterr().out.splitlines()


def test_the_old_name_lists_the_same_and_says_it_is_the_old_name(
        capsys: pytest.CaptureFixture[str]) -> None:
    listed = _listing(capsys)
    assert main(["scenarios"]) == EXIT_OK
    out, err = capsys.readouterr()
    assert out.splitlines() == listed
    assert "`fwds scenario list`" in err


def test_show_prints_the_scenario_file_as_it_is(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenario", "show", "default"]) == EXIT_OK
    assert capsys.readouterr().out == resolve("default").read_text(encoding="utf-8")


def test_show_refuses_a_scenario_that_is_neither_file_nor_shipped(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenario", "show", "no_such_scenario"]) == EXIT_BAD_INPUT
    assert "no_such_scenario" in capsys.readouterr().err


def test_new_spaces_the_slots_three_wheelbases_apart_unless_told(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert DEFAULT_SPACING == generate.SPACING_IN_WHEELBASES * generate.WHEELBASE
    out = tmp_path / "v.yaml"
    assert main(["scenario", "new", "--followers", "3", "--shape", "v", "--out",
                 str(out)]) == EXIT_OK
    assert f"{DEFAULT_SPACING:g} m apart" in capsys.readouterr().out
    assert load_scenario(out).formation.followers[0].slot.distance == pytest.approx(
        DEFAULT_SPACING)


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
