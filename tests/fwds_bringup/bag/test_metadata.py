"""A bag's metadata read one way: a directory's metadata.yaml and the copy its MCAP file carries
say the same; no metadata is None; metadata that does not parse is a BagError naming the bag."""

from __future__ import annotations

from pathlib import Path

import pytest

from fwds_bringup.bag.errors import BagError
from fwds_bringup.bag.keys import SCENARIO_NAME_KEY
from fwds_bringup.bag.metadata import parse_metadata, read_metadata
from tests.support.bag_support import cut_bag, mcap_file
from tests.support.bringup_support import run_sim


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run_sim(tmp_path_factory.mktemp("metadata"), "default", 0.2) / "bag"


def test_the_directorys_metadata_and_its_mcap_files_copy_say_the_same(bag: Path) -> None:
    directory, embedded = read_metadata(bag), read_metadata(mcap_file(bag))
    assert directory is not None and embedded is not None
    assert directory.custom_data == embedded.custom_data
    assert directory.custom_data[SCENARIO_NAME_KEY] == "default"
    assert directory.relative_file_paths == [mcap_file(bag).name]


def test_a_directory_without_metadata_yaml_has_none(bag: Path, tmp_path: Path) -> None:
    assert read_metadata(cut_bag(bag, tmp_path / "cut", 10_000)) is None


@pytest.mark.parametrize("text", ["rosbag2_bagfile_information: [unclosed\n  : :\n",
                                  "- just\n- a list\n"])
def test_metadata_that_is_not_a_bags_is_refused_naming_the_bag(text: str, tmp_path: Path
                                                                ) -> None:
    with pytest.raises(BagError, match="cannot read the bag's metadata") as caught:
        parse_metadata(text, tmp_path)
    assert caught.value.path == tmp_path
