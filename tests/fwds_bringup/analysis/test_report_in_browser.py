"""``fwds report``'s report.html as a reader's browser shows it (headless Chromium): it loads
with no console error and asks for nothing outside itself, every figure decodes, the tables
have a row per bag and per follower with each heading aligned as its column, and it looks as
the stored screenshot does."""

from __future__ import annotations

from pathlib import Path

import pytest

from fwds_bringup.cli import EXIT_OK, main
from tests.support.bringup_support import short_scenario
from tests.support.browser import compared, opened

TOLERANCE = 0.005
"""The share of a screenshot's pixels that may differ from the stored one's."""


def test_a_two_bag_report_reads_right_in_a_browser(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # the page names the bags as given: the same on every machine
    for name, controller in (("front_point", "front_point"), ("cascade", "cascade")):
        scenario = short_scenario(tmp_path, "default", 3.0)
        assert main(["sim", str(scenario), "--controller", controller, "--out", name,
                     "--no-figures"]) == EXIT_OK
    assert main(["report", "front_point/bag", "cascade/bag", "--out", "report"]) == EXIT_OK
    with opened(tmp_path / "report" / "report.html") as seen:
        assert seen.errors == []
        assert all(url.startswith(("file:", "data:")) for url in seen.requests), seen.requests
        widths = seen.image_widths()
        assert widths and min(widths) > 0
        assert seen.rows("table.bags") == 2
        assert seen.rows("table.metrics") == 4  # two followers in each bag
        assert seen.misaligned_headings() == []
        assert compared(seen.page, "report_two_bags", tmp_path) <= TOLERANCE
