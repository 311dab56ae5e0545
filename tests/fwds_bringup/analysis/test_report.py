"""``fwds report``: the metrics a run wrote, again from its bag; the report page; several bags
side by side; a bag cut short reported up to where it ends; a damaged bag, or one lacking
topics, exits 2."""

from __future__ import annotations

import base64
import dataclasses
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import jinja2
import numpy as np
import pytest
import yaml

from fwds_bringup.analysis import report_page
from fwds_bringup.analysis.figures import steering_figure
from fwds_bringup.analysis.metrics import DEFAULT_THRESHOLD, compute_metrics
from fwds_bringup.analysis.pipeline import default_labels
from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.analysis.series import RunData
from fwds_bringup.bag.run_directory import RunDirectory
from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, main
from tests.support.bag_support import (
    chunks,
    copy_without,
    cut_bag,
    killed_recording,
    mcap_file,
)
from tests.support.bringup_support import diverging_scenario, run_sim
from tests.support.metrics_support import valid_document

FIGURES = ["fig4a_trajectories.png", "fig4b_velocities.png", "fig4c_position_error.png",
           "fig4d_heading_error.png", "fig_steering.png"]
COMPARISON = ["compare_heading_error.png", "compare_position_error.png",
              "compare_steering.png", "compare_trajectories.png"]
TABLE_KEYS = ("converged", "convergence_time_s", "rms_position_error_m",
              "final_position_error_m", "max_abs_nu", "max_abs_omega", "max_abs_phi_deg",
              "frame_switches", "saturation_time_s", "jam_events", "diverged")
"""The metrics the page's table must show for every follower."""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The default formation for 4 s (two 1 MiB chunks in its bag), threshold 10 cm."""
    return run_sim(tmp_path_factory.mktemp("report"), "default", 4.0, figures=True,
                   convergence_threshold=0.1)


@pytest.fixture(scope="module")
def reported(run_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``fwds report`` of :func:`run_dir`'s bag, labelled ``demo``: the output directory."""
    out = tmp_path_factory.mktemp("reported") / "report"
    assert main(["report", str(run_dir / "bag"), "--out", str(out), "--label", "demo"]) == (
        EXIT_OK)
    return out


@pytest.fixture(scope="module")
def jam_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """jamming_comparison for 20 s: its conventional follower jams at 18.6 s."""
    return run_sim(tmp_path_factory.mktemp("report_jam"), "jamming_comparison", 20.0)


class _Tables(HTMLParser):
    """Every ``<td data-key=...>`` row of a page, as {key: text}; and every src/href."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[dict[str, str]] = []
        self.references: list[tuple[str, str, str]] = []
        self._key: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = dict(attrs)
        self.references += [(tag, name, value or "") for name, value in attrs
                            if name in ("src", "href")]
        if tag == "tr":
            self.rows.append({})
        elif tag == "td":
            self._key = values.get("data-key")
            if self._key is not None:
                self.rows[-1][self._key] = ""

    def handle_data(self, data: str) -> None:
        if self._key is not None:
            self.rows[-1][self._key] += data

    def handle_endtag(self, tag: str) -> None:
        if tag == "td":
            self._key = None


def _page(out: Path) -> _Tables:
    tables = _Tables()
    tables.feed((out / "report.html").read_text(encoding="utf-8"))
    return tables


def _assert_row_shows(row: dict[str, str], entry: dict[str, Any]) -> None:
    for key in TABLE_KEYS:
        value, text = entry[key], row[key]
        if value is None:
            assert text == "-", key
        elif isinstance(value, bool):
            assert text == ("yes" if value else "no"), key
        else:  # shown to 4 significant digits
            assert float(text) == pytest.approx(value, rel=1e-3, abs=1e-12), key


def _assert_page_shows(out: Path, labelled: dict[str, Path]) -> None:
    """The page's metrics table has one row per follower of each labelled metrics.json."""
    rows = {(row["label"], row["follower"]): row for row in _page(out).rows if "label" in row}
    expected = set()
    for label, metrics_file in labelled.items():
        for name, entry in valid_document(metrics_file)["followers"].items():
            _assert_row_shows(rows[label, name], entry)
            expected.add((label, name))
    assert set(rows) == expected


_HOSTILE = "<script>alert('x')</script> & \"q\" | `c` \\"
"""Text a label, scenario or note may hold that neither page may pass through raw."""


def _hostile_page_run(out: Path) -> report_page.PageRun:
    """A bag whose every text field is hostile, with one follower and one figure (its bytes
    are not read: the pages take them as given)."""
    entry = {key: None for key in TABLE_KEYS}
    figure = out / "x" / 'a"b<i>.png'  # no caption of its own: the name is the caption
    return report_page.PageRun(
        label=_HOSTILE, bag=Path("/runs/a|b`c/bag"), scenario=_HOSTILE, controllers="paper",
        robots="leader (fwds)", note=_HOSTILE, figures=[figure],
        metrics={"duration_s": 1.5, "samples": 151, "threshold_m": 0.05,
                 "followers": {_HOSTILE: entry}})


def test_the_html_page_escapes_every_text_it_shows(tmp_path: Path) -> None:
    run = _hostile_page_run(tmp_path)
    page = report_page.html_page([run], [], tmp_path, {run.figures[0]: b"png"})
    assert "<script" not in page
    escaped = "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; &quot;q&quot; | `c` \\"
    assert f'<td class="text" data-key="follower">{escaped}</td>' in page
    assert f"<h2>{escaped}</h2>" in page  # the label as a section heading
    caption = "a&quot;b&lt;i&gt; (x/a&quot;b&lt;i&gt;.png)"
    assert f'alt="{caption}"><figcaption>{caption}</figcaption>' in page
    assert '<td class="text">/runs/a|b`c/bag</td>' in page
    tables = _Tables()
    tables.feed(page)
    (row,) = [row for row in tables.rows if "follower" in row]
    assert (row["label"], row["follower"]) == (_HOSTILE, _HOSTILE)  # as a browser reads it


def test_the_markdown_page_escapes_pipes_and_fences_the_bag_path(tmp_path: Path) -> None:
    page = report_page.markdown_page([_hostile_page_run(tmp_path)], [], tmp_path)
    text = "<script>alert('x')</script> & \"q\" \\| `c` \\\\"
    assert f"| {text} | {text} | - |" in page  # label and follower, then the first metric
    assert "| `` /runs/a\\|b`c/bag `` |" in page  # a longer fence than the path's backticks
    assert f"\n## {text}\n" in page
    assert page.endswith('\n![a"b<i> (x/a"b<i>.png)](<x/a"b<i>.png>)\n')


def test_a_markdown_table_is_its_heading_separator_and_row_lines() -> None:
    assert report_page.markdown_table(["a|b", "c"], [["1", "2"], ["3", "4"]]) == [
        "| a\\|b | c |", "|---|---|", "| 1 | 2 |", "| 3 | 4 |"]
    assert report_page.markdown_table(["a"], []) == ["| a |", "|---|"]


def test_a_page_template_given_too_few_values_fails_instead_of_printing_nothing() -> None:
    template = report_page.page_environment().get_template("report.md.j2")
    with pytest.raises(jinja2.UndefinedError, match="bag_rows"):
        template.render(title="t", bag_headings=[])


def test_report_on_a_bag_gives_the_metrics_the_run_wrote(run_dir: Path, reported: Path) -> None:
    written = valid_document(run_dir / "metrics.json")
    again = valid_document(reported / "metrics.json")
    assert again == written
    assert again["threshold_m"] == 0.1
    assert sorted(p.name for p in reported.glob("*.png")) == FIGURES
    assert sorted(p.name for p in run_dir.glob("*.png")) == FIGURES  # as the run wrote them


def test_the_report_page_is_self_contained_with_every_figure_embedded(reported: Path) -> None:
    out = reported
    page = (out / "report.html").read_text(encoding="utf-8")
    references = _page(out).references
    assert {(tag, name) for tag, name, _ in references} == {("img", "src")}
    prefix = "data:image/png;base64,"
    assert all(value.startswith(prefix) for _, _, value in references)
    embedded = {base64.b64decode(value[len(prefix):]) for _, _, value in references}
    assert embedded == {(out / name).read_bytes() for name in FIGURES}
    assert "<script" not in page
    assert "<link" not in page


def test_the_report_page_has_every_followers_row_with_the_numbers_of_metrics_json(
        run_dir: Path, reported: Path) -> None:
    out = reported
    _assert_page_shows(out, {"demo": out / "metrics.json"})
    page = (out / "report.html").read_text(encoding="utf-8")
    assert str(run_dir / "bag") in page  # the bag, its scenario and controller
    assert "<td class=\"text\">default</td>" in page
    assert "front_point" in page


def test_the_markdown_page_links_every_figure_by_a_relative_path(reported: Path) -> None:
    text = (reported / "report.md").read_text(encoding="utf-8")
    links = re.findall(r"!\[[^\]]*\]\(<([^>]+)>\)", text)
    assert sorted(links) == FIGURES
    for name in valid_document(reported / "metrics.json")["followers"]:
        assert f"| demo | {name} | yes |" in text


@pytest.mark.slow  # a whole batch run and report: seconds
def test_several_bags_each_get_the_single_bag_report_and_a_comparison(
        run_dir: Path, jam_dir: Path, tmp_path: Path) -> None:
    singles = {}
    for label, bag in (("default", run_dir / "bag"), ("jam", jam_dir / "bag")):
        assert main(["report", str(bag), "--out", str(tmp_path / label)]) == EXIT_OK
        singles[label] = valid_document(tmp_path / label / "metrics.json")
    out = tmp_path / "both"
    assert main(["report", str(run_dir / "bag"), str(jam_dir / "bag"), "--out", str(out),
                 "--label", "default", "jam"]) == EXIT_OK
    for label, single in singles.items():
        assert valid_document(out / label / "metrics.json") == single
        assert sorted(p.name for p in (out / label).glob("*.png")) == FIGURES
    assert sorted(p.name for p in out.glob("*.png")) == COMPARISON
    assert not (out / "metrics.json").exists()  # no bag's metrics stand for the others
    _assert_page_shows(out, {label: out / label / "metrics.json" for label in singles})
    links = re.findall(r"\]\(<([^>]+)>\)", (out / "report.md").read_text(encoding="utf-8"))
    assert sorted(links) == sorted(COMPARISON + [f"{label}/{name}" for label in singles
                                                 for name in FIGURES])


@pytest.mark.slow  # a 20 s batch run
def test_the_conventional_cars_jam_is_counted_and_marked_on_its_steering_panel(
        jam_dir: Path) -> None:
    metrics = valid_document(jam_dir / "metrics.json")["followers"]
    assert metrics["conventional"]["jam_events"] >= 1
    assert metrics["fwds"]["jam_events"] == 0
    (axes,) = steering_figure(read_run(jam_dir / "bag")).axes
    (marks,) = [line for line in axes.get_lines() if line.get_gid() == "jam:conventional"]
    times = np.asarray(marks.get_xdata(), dtype=np.float64)
    assert times.size == metrics["conventional"]["jam_events"]
    assert 18.5 <= times[0] <= 18.8  # the jam at 86 deg of steering the scenario describes


def test_labels_default_to_each_bags_run_directory_made_unique() -> None:
    assert default_labels([Path("runs/fwds/bag"), Path("other/fwds/bag"),
                           Path("x/my run.mcap"), Path("y/recording")]) == [
        "fwds", "fwds-2", "my_run", "recording"]


def test_labels_must_match_the_bags_one_to_one_and_name_directories(
        run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = str(run_dir / "bag")
    for labels in (["one"], ["same", "same"], ["a/b", "c"]):
        assert main(["report", bag, bag, "--out", str(tmp_path / "out"),
                     "--label", *labels]) == EXIT_BAD_INPUT
        assert "--label" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def _prefix(run: RunData, end: float) -> RunData:
    """``run`` with every series cut to the stamps up to ``end`` (s)."""
    def cut(series: Any) -> Any:
        keep = series.time <= end + 1e-9
        changes: dict[str, Any] = {}
        for field in dataclasses.fields(series):
            value = getattr(series, field.name)
            if field.name.startswith("cmd_"):
                changes[field.name] = value[series.cmd_time <= end + 1e-9]
            elif isinstance(value, np.ndarray):
                changes[field.name] = value[keep]
            elif isinstance(value, tuple):
                changes[field.name] = tuple(v for v, k in zip(value, keep, strict=True) if k)
        return dataclasses.replace(series, **changes)

    return dataclasses.replace(
        run, robots={name: dataclasses.replace(cut(robot), car=cut(robot.car))
                     for name, robot in run.robots.items()},
        followers={name: cut(series) for name, series in run.followers.items()})


def test_a_bag_cut_short_is_reported_up_to_where_it_ends(
        run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first, second = chunks(mcap_file(run_dir / "bag"))[:2]
    # As a crash leaves it: part of the second chunk written, no footer, no metadata.yaml.
    cut = cut_bag(run_dir / "bag", tmp_path / "crashed" / "bag", (second.start + second.end) // 2)
    out = tmp_path / "report"
    assert main(["report", str(cut), "--out", str(out)]) == EXIT_OK
    err = capsys.readouterr().err
    assert "bag.mcap is truncated" in err
    reported = valid_document(out / "metrics.json")
    end = reported["duration_s"]
    assert f"reported up to t = {end:.3f} s" in err
    # The whole first chunk (to its last sample, or the one before), nothing after it.
    assert first.last_ns / 1e9 - 0.01 - 1e-9 <= end <= first.last_ns / 1e9
    # The metrics are the whole run's up to that time (without the scenario, lost with the
    # metadata: the default threshold).
    whole = compute_metrics(_prefix(read_run(run_dir / "bag"), end), DEFAULT_THRESHOLD)
    assert reported == {**whole, "scenario": ""}
    assert (out / "fig_steering.png").is_file()
    assert "truncated" in (out / "report.html").read_text(encoding="utf-8")


def test_a_recording_killed_mid_run_is_reported_up_to_its_last_whole_chunk(
        run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first = chunks(mcap_file(run_dir / "bag"))[0]
    bag = killed_recording(run_dir / "bag", tmp_path / "bag", first.last_ns + 10**9)
    assert not (bag / "metadata.yaml").exists()
    out = tmp_path / "out"
    assert main(["report", str(bag), "--out", str(out)]) == EXIT_OK
    assert "bag.mcap is truncated" in capsys.readouterr().err
    # The chunk being filled when the process died is lost; the first one is whole.
    end = valid_document(out / "metrics.json")["duration_s"]
    assert first.last_ns / 1e9 - 0.01 - 1e-9 <= end <= first.last_ns / 1e9


def test_a_cut_bag_that_kept_its_metadata_is_reported_with_its_scenario(
        run_dir: Path, tmp_path: Path) -> None:
    second = chunks(mcap_file(run_dir / "bag"))[1]
    cut = cut_bag(run_dir / "bag", tmp_path / "bag", second.start + 100, keep_metadata=True)
    assert main(["report", str(cut), "--out", str(tmp_path / "out")]) == EXIT_OK
    reported = valid_document(tmp_path / "out" / "metrics.json")
    assert (reported["scenario"], reported["threshold_m"]) == ("default", 0.1)


def test_a_cut_bag_without_metadata_takes_the_scenario_fwds_run_left_beside_it(
        run_dir: Path, tmp_path: Path) -> None:
    second = chunks(mcap_file(run_dir / "bag"))[1]
    cut = cut_bag(run_dir / "bag", tmp_path / "crashed" / "bag", second.start + 100)
    scenario_text = yaml.safe_dump(yaml.safe_load(read_run(run_dir / "bag").scenario_yaml))
    RunDirectory(tmp_path / "crashed").scenario.write_text(scenario_text, encoding="utf-8")
    assert main(["report", str(cut), "--out", str(tmp_path / "out")]) == EXIT_OK
    reported = valid_document(tmp_path / "out" / "metrics.json")
    assert (reported["scenario"], reported["threshold_m"]) == ("default", 0.1)


def test_report_on_a_damaged_bag_exits_2_naming_it(run_dir: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    damaged = tmp_path / "damaged"
    shutil.copytree(run_dir / "bag", damaged)
    (mcap_file(damaged)).write_bytes(b"not an mcap file")
    assert main(["report", str(damaged), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "damaged" in err
    assert str(damaged) in err


def test_report_on_a_bag_cut_inside_its_header_exits_2_naming_the_file(
        run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cut = cut_bag(run_dir / "bag", tmp_path / "bag", 20)
    assert main(["report", str(cut), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert str(mcap_file(cut)) in err
    assert "damaged" in err


def test_report_on_a_missing_bag_exits_2(tmp_path: Path) -> None:
    assert main(["report", str(tmp_path / "none"), "--out", str(tmp_path / "out")]) == (
        EXIT_BAD_INPUT)


@pytest.mark.parametrize(("dropped", "named"), [
    ({"/follower1/odom"}, "/follower1/odom"),
    # In the scenario file's robot order (short_scenario writes its keys sorted).
    ({"/follower2/cmd_drive", "/leader/joint_states"}, "/follower2/cmd_drive, "
                                                       "/leader/joint_states"),
])
def test_report_on_a_bag_lacking_topics_it_needs_exits_2_naming_them(
        run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], dropped: set[str],
        named: str) -> None:
    bag = copy_without(run_dir / "bag", tmp_path / "bag", dropped)
    assert main(["report", str(bag), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{bag}: the bag lacks topics a report needs: {named}" in err


def test_report_on_a_diverged_run_exits_1(tmp_path: Path) -> None:
    scenario = diverging_scenario(tmp_path)
    run = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(run), "--controller", "paper",
                 "--no-figures"]) == EXIT_FAILED
    assert main(["report", str(run / "bag"), "--out", str(tmp_path / "out"),
                 "--no-figures"]) == EXIT_FAILED
