"""A bag's raw messages streamed whatever its shape: a whole directory through rosbags, only the
wanted topics, with its metadata; the same bag cut short read up to its last whole record and
said so; a bare MCAP file with the metadata it carries."""

from __future__ import annotations

from pathlib import Path

import pytest

from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.stream import Streamed, stream_bag
from fwds_sim.wire.contract import CLOCK_TOPIC, odom_topic
from tests.support.bag_support import chunks, cut_bag, mcap_file
from tests.support.bringup_support import run_sim

WANTED = {CLOCK_TOPIC, odom_topic("leader")}


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sim(tmp_path_factory.mktemp("stream"), "default", 0.5) / "bag"


def _streamed(path: Path) -> tuple[Streamed, set[str], list[tuple[str, int]]]:
    seen: set[str] = set()
    taken: list[tuple[str, int]] = []

    def wants(topic: str, _msgtype: str) -> bool:
        seen.add(topic)
        return topic in WANTED

    return stream_bag(path, wants, lambda topic, _t, log_ns, _raw: taken.append(
        (topic, log_ns))), seen, taken


def test_a_whole_directory_streams_the_wanted_topics_with_its_metadata(bag: Path) -> None:
    streamed, seen, taken = _streamed(bag)
    assert streamed.truncation is None and streamed.directory_metadata
    assert streamed.metadata is not None and streamed.metadata.custom_data
    assert seen > WANTED
    assert {topic for topic, _ in taken} == WANTED
    assert len(taken) == 2 * 51  # 0.5 s at 10 ms, both ends


def test_a_bag_cut_short_streams_its_whole_chunks_and_says_where_it_ends(
        bag: Path, tmp_path: Path) -> None:
    _, _, whole = _streamed(bag)
    last = chunks(mcap_file(bag))[-1]
    # Its writer killed after the last chunk: no summary, no footer, no metadata.yaml.
    streamed, _, taken = _streamed(cut_bag(bag, tmp_path / "cut", last.end))
    assert streamed.truncation is not None and streamed.metadata is None
    assert sorted(taken) == sorted(whole)
    # Inside that chunk: only the chunks before it are whole.
    streamed, _, taken = _streamed(cut_bag(bag, tmp_path / "inside", last.end - 10))
    assert streamed.truncation is not None
    assert len(taken) < len(whole)


def test_a_bare_mcap_file_streams_with_the_metadata_it_carries(bag: Path) -> None:
    streamed, _, taken = _streamed(mcap_file(bag))
    assert streamed.truncation is None and not streamed.directory_metadata
    assert streamed.metadata is not None and streamed.metadata.custom_data
    assert len(taken) == len(_streamed(bag)[2])


def test_a_path_that_is_no_bag_is_refused(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such bag"):
        stream_bag(tmp_path / "none", lambda *_: True, lambda *_: None)
    with pytest.raises(BagError, match=r"no metadata\.yaml and no \.mcap file"):
        stream_bag(tmp_path, lambda *_: True, lambda *_: None)
