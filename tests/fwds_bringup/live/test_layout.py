"""The shipped Foxglove layout (live/layout.py, docs/foxglove/fwds_layout.json): the checked-in
file is what the module makes, every panel it places is configured and every one configured is
placed, and each topic and message path it shows is in a default run's bag, its field in
range of the recorded messages."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest

from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.bag.reader import Bag, read_bag
from fwds_bringup.live.layout import SCENE, foxglove_layout, layout_text, plot_paths
from tests.support.bringup_support import run_sim
from tests.support.dds_support import ROOT

SHIPPED = ROOT / "docs" / "foxglove" / "fwds_layout.json"
PATH = re.compile(r"^(?P<topic>/[\w/]+)\.(?P<field>\w+)\[(?P<index>\d+)\]$")


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Bag:
    return read_bag(run_sim(tmp_path_factory.mktemp("layout"), "default", 1.0) / "bag")


def _placed(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return [*_placed(node["first"]), *_placed(node["second"])]


def test_the_shipped_layout_is_what_the_module_makes() -> None:
    assert SHIPPED.read_text(encoding="utf-8") == layout_text()


def test_every_panel_placed_is_configured_and_every_one_configured_is_placed() -> None:
    layout = json.loads(SHIPPED.read_text(encoding="utf-8"))
    placed = _placed(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"]) and len(set(placed)) == len(placed)


def test_each_topic_and_path_it_shows_is_in_a_default_runs_bag(bag: Bag) -> None:
    topics = {t.name: t.msgtype for t in bag.topics}
    assert set(foxglove_layout()["configById"][SCENE]["topics"]) <= set(topics)
    for paths in plot_paths(("follower1", "follower2")).values():
        for value, _ in paths:
            match = PATH.match(value)
            assert match is not None and match["topic"] in topics, value
            raw = next(m.raw for m in bag.messages if m.topic == match["topic"])
            message = TYPESTORE.deserialize_cdr(raw, topics[match["topic"]])
            assert int(match["index"]) < len(getattr(message, match["field"])), value


def test_the_layout_plots_the_followers_it_is_made_for() -> None:
    paths = [p["value"] for panel in foxglove_layout(("a", "b", "c"))["configById"].values()
             for p in panel.get("paths", [])]
    assert sum("/c/" in p for p in paths) == 3  # c's error, wheel speed and steering rate
