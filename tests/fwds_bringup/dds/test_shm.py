"""Fast DDS's shared-memory leftovers: a segment or port whose lock nobody holds is found and
removed with the files that go with it, one whose lock is held is kept; a port without a lock
file goes only if it is of the run's domain, written since it started and mapped by nobody; and
a run one of whose processes is killed leaves none of its files behind."""

from __future__ import annotations

import fcntl
import mmap
import os
import re
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from fwds_bringup.dds.shm import domain_ports, leftovers, remove_leftovers, unlocked_ports
from tests.support.bringup_support import short_scenario
from tests.support.dds_support import kill_node, start_run

SEGMENT = "fastrtps_0123456789abcdef"


def make(folder: Path, *names: str) -> list[Path]:
    paths = [folder / name for name in names]
    for path in paths:
        path.write_bytes(b"\0" * 64)
    return paths


@contextmanager
def held(lock: Path) -> Iterator[None]:
    """An flock on ``lock`` for the block, as a live Fast DDS process holds its own."""
    fd = os.open(lock, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        yield
    finally:
        os.close(fd)


def test_a_segment_and_a_port_nobody_holds_go_with_their_files(tmp_path: Path) -> None:
    files = make(tmp_path, SEGMENT, f"{SEGMENT}_el", "fastrtps_port7411",
                 "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex", "unrelated")
    assert {leftover.lock.name for leftover in leftovers(tmp_path)} == {
        f"{SEGMENT}_el", "fastrtps_port7411_el"}
    assert sorted(p.name for p in remove_leftovers(tmp_path)) == sorted(
        p.name for p in files[:5])
    assert [p.name for p in tmp_path.iterdir()] == ["unrelated"]


def test_a_segment_whose_lock_is_held_is_kept(tmp_path: Path) -> None:
    live = make(tmp_path, SEGMENT, f"{SEGMENT}_el", "fastrtps_port7413", "fastrtps_port7413_sl")
    dead = make(tmp_path, "fastrtps_fedcba9876543210", "fastrtps_fedcba9876543210_el")
    with held(live[1]), held(live[3]):
        assert {p.name for p in remove_leftovers(tmp_path)} == {p.name for p in dead}
    assert all(p.exists() for p in live)


def test_a_port_without_a_lock_goes_only_if_it_is_the_runs_new_and_unmapped(
        tmp_path: Path) -> None:
    since = time.time() - 1.0
    ours = domain_ports(7).start + 11
    mine, other, process, old, mapped = make(
        tmp_path, f"fastrtps_port{ours}", f"fastrtps_port{domain_ports(8).start + 11}",
        "fastrtps_port7001", "fastrtps_port7003", "fastrtps_port7005")
    os.utime(old, (since - 60.0, since - 60.0))
    with mapped.open("r+b") as file, mmap.mmap(file.fileno(), 0):
        found = {leftover.lock.name for leftover in unlocked_ports((7,), since, tmp_path)}
        assert found == {mine.name, process.name}
        assert {p.name for p in remove_leftovers(tmp_path, domain_id=7, since=since)} == found
    assert other.exists() and old.exists() and mapped.exists()


@pytest.mark.dds
@pytest.mark.timeout(90)
def test_a_run_one_of_whose_processes_is_killed_leaves_none_of_its_files(
        tmp_path: Path) -> None:
    before, since = {leftover.lock for leftover in leftovers()}, time.time()
    process = start_run(short_scenario(tmp_path, "default", 120.0), tmp_path / "run")
    output = kill_node(process, "nodes ready", 1.0,
                       tmp_path / "run" / "params" / "car_follower2.yaml")
    assert process.returncode == 1, output
    assert {leftover.lock for leftover in leftovers()} <= before
    assert isinstance(process.args, list)
    (domain,) = re.findall(r"--domain-id (\d+)", " ".join(process.args))
    assert unlocked_ports((int(domain),), since) == []
