"""``fwds info``: a bag's topics, types and counts; a bag cut short is listed as far as it
goes and said to be truncated; a missing or damaged bag exits 2."""

from __future__ import annotations

import shutil
from collections import Counter
from pathlib import Path
from typing import cast

import pytest
import yaml
from mcap.records import Channel as McapChannel
from mcap.records import Chunk as McapChunk
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.interfaces import ConnectionExtRosbag2
from rosbags.rosbag2 import Reader

from fwds_bringup.bag.info import bag_info
from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from fwds_sim.wire.contract import LEADER_POSTURE_TOPIC, odom_topic
from tests.support.bag_support import chunks, cut_bag, mcap_file, with_publishers
from tests.support.bringup_support import run_sim


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sim(tmp_path_factory.mktemp("info"), "straight_line", 1.0) / "bag"


@pytest.fixture(scope="module")
def long_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A bag of more than one chunk (1 MiB each), so a cut can leave whole chunks."""
    bag = run_sim(tmp_path_factory.mktemp("info_long"), "default", 3.0) / "bag"
    assert len(chunks(mcap_file(bag))) >= 2
    return bag


def test_info_counts_every_topic_of_a_sim_bag(bag: Path) -> None:
    summary = bag_info(bag)
    counts = {t.name: t.count for t in summary.topics}
    assert counts[odom_topic("leader")] == 101
    assert counts[LEADER_POSTURE_TOPIC] == 101
    assert summary.messages == sum(counts.values())
    assert summary.storage == "mcap"
    assert (summary.start_ns, summary.end_ns) == (0, 10**9)


def test_a_bare_mcap_file_gives_the_same_topics_and_counts(bag: Path) -> None:
    (mcap_file,) = bag.glob("*.mcap")
    bare = {(t.name, t.msgtype, t.count) for t in bag_info(mcap_file).topics}
    assert bare == {(t.name, t.msgtype, t.count) for t in bag_info(bag).topics}


def test_info_prints_the_topic_table(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(bag)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "Duration:          1.000000000 s" in out
    assert "nav_msgs/msg/Odometry" in out


def test_a_missing_bag_exits_2_naming_it(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(tmp_path / "nothing")]) == EXIT_BAD_INPUT
    assert "nothing" in capsys.readouterr().err


def test_a_bare_mcap_file_cut_inside_its_header_exits_2_naming_it(
        bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(mcap_file(bag).read_bytes()[:20])  # the magic and part of the header
    assert main(["info", str(cut)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "cut.mcap" in err
    assert "damaged" in err


def test_a_file_that_is_no_mcap_at_all_exits_2(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"this is not a recording" * 100)
    assert main(["info", str(garbage)]) == EXIT_BAD_INPUT
    assert "garbage.mcap" in capsys.readouterr().err


def _first_chunk_counts(bag: Path) -> Counter[str]:
    """Messages per topic in the first chunk of ``bag``'s whole MCAP file, read from the chunk
    record itself: a chunk can end amid messages sharing its last log time."""
    with mcap_file(bag).open("rb") as stream:
        records = list(StreamReader(stream, emit_chunks=True).records)
    first = next(r for r in records if isinstance(r, McapChunk))
    inside = breakup_chunk(first)
    # Channels may be in the chunk or, repeated, in the summary section.
    topics = {r.id: r.topic for r in (*records, *inside) if isinstance(r, McapChannel)}
    return Counter(topics[r.channel_id] for r in inside if isinstance(r, McapMessage))


def test_a_bag_cut_short_lists_what_its_whole_chunks_hold_and_says_truncated(
        long_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    first, second = chunks(mcap_file(long_bag))[:2]
    keep = (second.start + second.end) // 2  # cut inside the second chunk
    cut = cut_bag(long_bag, tmp_path / "bag", keep)  # and no metadata.yaml, as a crash leaves
    summary = bag_info(cut)
    expected = _first_chunk_counts(long_bag)
    assert {t.name: t.count for t in summary.topics} == expected
    assert summary.messages == sum(expected.values())
    assert (summary.start_ns, summary.end_ns) == (0, first.last_ns)
    assert summary.truncation is not None
    assert summary.truncation.readable_bytes <= keep
    assert main(["info", str(cut)]) == EXIT_OK
    out = capsys.readouterr().out
    assert (f"bag.mcap is truncated: readable up to byte {summary.truncation.readable_bytes:,} "
            f"of {keep:,}") in out


def test_a_directory_whose_mcap_lost_its_footer_reads_as_its_bare_file(
        long_bag: Path, tmp_path: Path) -> None:
    first, second = chunks(mcap_file(long_bag))[:2]
    cut = cut_bag(long_bag, tmp_path / "bag", second.end - 10, keep_metadata=True)
    directory, bare = bag_info(cut), bag_info(mcap_file(cut))
    assert directory.topics == bare.topics
    assert (directory.end_ns, directory.truncation) == (first.last_ns, bare.truncation)


PUBLISHER_NOTES: list[dict[str, object]] = [
    {"topic": LEADER_POSTURE_TOPIC, "node": "/leader_driver", "gid": "01", "first_seen": "t0",
     "last_seen": "t9", "expected": True},
    {"topic": LEADER_POSTURE_TOPIC, "node": "/intruder", "gid": "ff", "first_seen": "t3",
     "last_seen": "t6", "expected": False}]


def test_info_lists_the_publishers_the_run_did_not_start(
        bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    noted = with_publishers(bag, tmp_path / "bag", PUBLISHER_NOTES)
    assert main(["info", str(noted)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "Publishers:        2 seen, 1 not started by the run" in out
    assert f"  {LEADER_POSTURE_TOPIC}  /intruder  gid ff  t3 .. t6" in out
    assert "/leader_driver" not in out
    assert "Publishers:" not in bag_info(bag).text()  # a batch bag has no notes


def test_malformed_publisher_notes_exit_2_naming_the_key(
        bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    noted = with_publishers(bag, tmp_path / "bag", PUBLISHER_NOTES)
    meta = noted / "metadata.yaml"
    meta.write_text(meta.read_text().replace("topic:", "- topic:"))  # not a list of mappings
    assert main(["info", str(noted)]) == EXIT_BAD_INPUT
    assert "fwds.publishers" in capsys.readouterr().err


def test_a_directory_summarised_from_its_metadata_agrees_with_rosbags_reader(bag: Path) -> None:
    summary = bag_info(bag)
    with Reader(bag) as reader:
        expected = sorted((c.topic, c.msgtype, c.msgcount,
                           cast(ConnectionExtRosbag2, c.ext).serialization_format)
                          for c in reader.connections)
        # rosbags' end time is one nanosecond past the last message.
        times = (reader.start_time, reader.end_time - 1, reader.message_count)
    assert [(t.name, t.msgtype, t.count, t.serialization) for t in summary.topics] == expected
    assert (summary.start_ns, summary.end_ns, summary.messages) == times


def test_a_bag_whose_metadata_names_a_missing_file_exits_2_naming_it(
        bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    copy = shutil.copytree(bag, tmp_path / "bag")
    mcap_file(copy).unlink()
    assert main(["info", str(copy)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert str(copy) in err
    assert "missing" in err
    assert mcap_file(bag).name in err


def test_metadata_without_a_field_exits_2_naming_the_field(
        bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    copy = shutil.copytree(bag, tmp_path / "bag")
    meta = copy / "metadata.yaml"
    document = yaml.safe_load(meta.read_text())
    del document["rosbag2_bagfile_information"]["starting_time"]
    meta.write_text(yaml.safe_dump(document))
    assert main(["info", str(copy)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "metadata" in err
    assert "starting_time" in err
