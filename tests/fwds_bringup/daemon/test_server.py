"""The daemon end to end, as a user meets it through ``fwds``: a command it serves gives the
same bag bytes, output and exit code as a command run in its own process; bad input still
exits 2 with the same message; Ctrl-C at the caller ends the worker; code changed since the
daemon started is never run; ``fwds daemon stop`` ends it and removes its socket."""

from __future__ import annotations

import filecmp
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from fwds_bringup.daemon import client
from fwds_bringup.daemon.server import Fingerprint
from fwds_bringup.verbs import info as info_verb
from tests.support.bringup_support import short_scenario

_TIMEOUT_S = 180


def _fwds(env: dict[str, str], *argv: str, cwd: Path | None = None,
          ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "fwds_bringup.cli", *argv], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=_TIMEOUT_S, check=False)


def _workers(daemon_pid: int) -> list[int]:
    """The daemon's child processes (its workers)."""
    children = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError):
            continue
        if int(fields[1]) == daemon_pid and fields[0] != "Z":
            children.append(int(stat.parent.name))
    return children


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """A daemon of its own (its directory in a temporary one); yields the environment that
    reaches it."""
    directory = tmp_path_factory.mktemp("daemon") / "sockets"
    env = {**os.environ, client.DIR_VARIABLE: str(directory)}
    env.pop(client.NO_DAEMON, None)
    started = _fwds(env, "daemon", "start")
    assert started.returncode == 0, started.stdout + started.stderr
    assert "fwds daemon: started: pid" in started.stdout
    yield env
    _fwds(env, "daemon", "stop")


def _ping(env: dict[str, str]) -> dict[str, object]:
    status = _fwds(env, "daemon", "status")
    assert status.returncode == 0, status.stdout + status.stderr
    pid = int(status.stdout.split("pid ")[1].split(",")[0])
    served = int(status.stdout.split(", ")[1].split()[0])
    return {"pid": pid, "served": served}


def test_outputs_of_a_served_sim_are_byte_identical_to_its_own_process(
        daemon: dict[str, str], tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path, "default", 4.0)
    before = int(str(_ping(daemon)["served"]))
    # --out relative: the worker works in the caller's directory.
    warm = _fwds(daemon, "sim", str(scenario), "--out", "warm", cwd=tmp_path)
    alone = _fwds({**daemon, client.NO_DAEMON: "1"}, "sim", str(scenario), "--out", "alone",
                  cwd=tmp_path)
    assert warm.returncode == alone.returncode == 0, warm.stderr + alone.stderr
    assert _ping(daemon)["served"] == before + 1  # the first ran in the daemon, not the other
    assert warm.stdout == alone.stdout.replace("alone", "warm")
    names = sorted(p.relative_to(tmp_path / "alone") for p in (tmp_path / "alone").rglob("*")
                   if p.is_file())
    assert Path("bag/metadata.yaml") in names and Path("fig4a_trajectories.png") in names
    match, mismatch, errors = filecmp.cmpfiles(tmp_path / "alone", tmp_path / "warm",
                                               [str(n) for n in names], shallow=False)
    assert not mismatch and not errors and len(match) == len(names)


def test_report_and_info_through_the_daemon_answer_as_in_their_own_process(
        daemon: dict[str, str], tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path, "straight_line", 2.0)
    assert _fwds(daemon, "sim", str(scenario), "--out", str(tmp_path / "run"),
                 "--no-figures").returncode == 0
    bag = str(tmp_path / "run" / "bag")
    for argv in (["info", bag], ["report", bag, "--out", str(tmp_path / "report"),
                                 "--no-figures"]):
        warm, alone = _fwds(daemon, *argv), _fwds({**daemon, client.NO_DAEMON: "1"}, *argv)
        assert (warm.returncode, warm.stdout, warm.stderr) == (
            alone.returncode, alone.stdout, alone.stderr)
        assert warm.returncode == 0
    metrics = json.loads((tmp_path / "report" / "metrics.json").read_text())
    assert set(metrics["followers"]) == {"follower1", "follower2"}


def test_commands_at_once_each_get_a_worker_and_their_own_output(
        daemon: dict[str, str], tmp_path: Path) -> None:
    scenarios = []
    for name in ("straight_line", "default", "circle_1m"):
        (tmp_path / name).mkdir()
        scenarios.append(short_scenario(tmp_path / name, name, 2.0))
    before = int(str(_ping(daemon)["served"]))
    callers = [subprocess.Popen([sys.executable, "-m", "fwds_bringup.cli", "sim", str(path),
                                 "--out", str(path.parent / "run"), "--no-figures"],
                                env=daemon, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True) for path in scenarios]
    outputs = [caller.communicate(timeout=_TIMEOUT_S) for caller in callers]
    assert [caller.returncode for caller in callers] == [0, 0, 0], outputs
    for path, (stdout, _) in zip(scenarios, outputs, strict=True):
        assert f"bag:     {path.parent / 'run' / 'bag'}" in stdout
        assert (path.parent / "run" / "metrics.json").is_file()
    assert _ping(daemon)["served"] == before + 3


def test_bad_input_through_the_daemon_exits_2_naming_what_is_wrong(
        daemon: dict[str, str], tmp_path: Path) -> None:
    missing = tmp_path / "nothing"
    for argv, expected in ((["info", str(missing)], f"{missing}: no such bag"),
                           (["sim", "no_such_scenario", "--out", str(tmp_path / "o")],
                            "no_such_scenario"),
                           (["sim"], "the following arguments are required")):
        warm = _fwds(daemon, *argv)
        alone = _fwds({**daemon, client.NO_DAEMON: "1"}, *argv)
        assert warm.returncode == alone.returncode == 2
        assert warm.stderr == alone.stderr and expected in warm.stderr


def test_ctrl_c_at_the_caller_ends_its_worker_with_exit_code_130(
        daemon: dict[str, str], tmp_path: Path) -> None:
    # Long enough that the bag is still being written when the signal comes.
    scenario = short_scenario(tmp_path, "default", 2000.0)
    pid = int(str(_ping(daemon)["pid"]))
    caller = subprocess.Popen(
        [sys.executable, "-m", "fwds_bringup.cli", "sim", str(scenario), "--out",
         str(tmp_path / "long"), "--no-figures"], env=daemon, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not _workers(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _workers(pid), "no worker started"
    time.sleep(1.0)
    caller.send_signal(signal.SIGINT)
    _, _ = caller.communicate(timeout=60)
    assert caller.returncode == 130
    deadline = time.monotonic() + 10
    while _workers(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _workers(pid) == []


def test_a_fingerprint_tells_which_files_changed(tmp_path: Path) -> None:
    files = [tmp_path / "a.py", tmp_path / "b.py"]
    for path in files:
        path.write_text("x = 1\n")
    fingerprint = Fingerprint.of([str(path) for path in files])
    assert fingerprint.changed() == []
    files[1].write_text("x = 22\n")
    files[0].unlink()
    assert fingerprint.changed() == [str(files[0]), str(files[1])]


def test_a_daemon_whose_code_changed_refuses_stops_and_the_command_runs_here(
        daemon: dict[str, str], tmp_path: Path) -> None:
    pid = int(str(_ping(daemon)["pid"]))
    module = Path(info_verb.__file__).resolve()
    status = module.stat()
    os.utime(module, ns=(status.st_atime_ns, status.st_mtime_ns + 1_000_000_000))
    try:
        done = _fwds(daemon, "info", str(tmp_path / "nothing"))
    finally:
        os.utime(module, ns=(status.st_atime_ns, status.st_mtime_ns))
    assert done.returncode == 2  # run here: the missing bag's error, not the daemon's
    assert f"the daemon (pid {pid}) has older code than" in done.stderr
    assert "running without it" in done.stderr
    deadline = time.monotonic() + 10
    while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _fwds(daemon, "daemon", "status").returncode == 1
    assert not any(Path(daemon[client.DIR_VARIABLE]).glob("*.sock"))
    restarted = _fwds(daemon, "daemon", "start")
    assert restarted.returncode == 0, restarted.stderr


def test_stop_ends_the_daemon_and_removes_its_socket(daemon: dict[str, str]) -> None:
    pid = int(str(_ping(daemon)["pid"]))
    stopped = _fwds(daemon, "daemon", "stop")
    assert stopped.returncode == 0 and f"stopped (pid {pid})" in stopped.stdout
    assert not any(Path(daemon[client.DIR_VARIABLE]).glob("*.sock"))
    assert _fwds(daemon, "daemon", "status").returncode == 1
    assert _fwds(daemon, "daemon", "stop").stdout.strip() == "fwds daemon: not running"
    assert _fwds(daemon, "daemon", "start").returncode == 0  # for the fixture to stop
