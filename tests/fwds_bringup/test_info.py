"""``fwds info``: a bag's topics, types and counts; a missing or damaged bag exits 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from fwds_bringup.cli import EXIT_BAD_INPUT, EXIT_OK, main
from fwds_bringup.info import bag_info
from fwds_kinematics.contract import LEADER_POSTURE_TOPIC, odom_topic
from tests.support.bringup_support import short_scenario


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("info")
    scenario = short_scenario(folder, "straight_line", 1.0)
    assert main(["sim", str(scenario), "--out", str(folder / "run")]) == EXIT_OK
    return folder / "run" / "bag"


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


def test_a_truncated_mcap_file_exits_2(bag: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    (mcap_file,) = bag.glob("*.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(mcap_file.read_bytes()[: mcap_file.stat().st_size // 2])
    assert main(["info", str(cut)]) == EXIT_BAD_INPUT
    assert "cut.mcap" in capsys.readouterr().err
