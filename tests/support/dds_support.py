"""What the tests over DDS (tests/fwds_bringup) share: a free domain per run, finding a run's
node processes (and killing one), and reading a bag back with both readers.

Every run a test starts picks its own ROS_DOMAIN_ID and stays on loopback (``fwds run``
checks it); every wait here is bounded.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from fwds_bringup.analysis.series import RunData
from fwds_bringup.dds.env import free_domain
from fwds_kinematics.batch import SimResult
from fwds_sim.wire.time import first_stamp_ns
from tests.support.dds_guard import refuse_unmarked

ROOT = Path(__file__).resolve().parents[2]
_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def domain() -> int:
    """A domain whose ports are free now, for one run of up to 10 participants."""
    refuse_unmarked()
    return free_domain(participants=10)


def start_run(scenario: Path, out: Path, *args: str, env: dict[str, str] | None = None,
              domain_id: int | None = None) -> subprocess.Popen[str]:
    """``fwds run SCENARIO --out OUT --domain-id <free, or domain_id> ARGS`` as a child
    process."""
    command = [sys.executable, "-m", "fwds_bringup.cli", "run", str(scenario), "--out", str(out),
               "--domain-id", str(domain() if domain_id is None else domain_id), *args]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env if env is not None else dict(os.environ), cwd=ROOT)


def wait_for_line(run: subprocess.Popen[str], text: str, timeout: float) -> list[str]:
    """Read ``run``'s output until a line contains ``text``; the lines so far."""
    assert run.stdout is not None
    deadline = time.monotonic() + timeout
    lines: list[str] = []
    os.set_blocking(run.stdout.fileno(), False)
    while time.monotonic() < deadline:
        line = run.stdout.readline()
        if line:
            lines.append(line)
            if text in line:
                return lines
        elif run.poll() is not None:
            break
        else:
            time.sleep(0.02)
    msg = f"no line with {text!r} within {timeout:g} s; output so far:\n{''.join(lines)}"
    raise AssertionError(msg)


def finish(run: subprocess.Popen[str], timeout: float) -> str:
    """Wait for ``run`` to exit (killing it after ``timeout`` s); the rest of its output."""
    try:
        output, _ = run.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        run.send_signal(signal.SIGTERM)
        output, _ = run.communicate(timeout=15)
        raise
    return output or ""


def processes_naming(text: str) -> list[int]:
    """Process ids whose command line contains ``text`` (e.g. a run's params folder)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue
            if text in cmdline:
                pids.append(int(entry.name))
    return pids


def after_line(run: subprocess.Popen[str], text: str, settle: float,
               then: Callable[[], None]) -> str:
    """Once ``run`` (a ``fwds`` command) has printed a line with ``text`` and ``settle`` s more
    have passed, call ``then``; the command's output once it has ended."""
    try:
        wait_for_line(run, text, timeout=60)
        time.sleep(settle)
        then()
    finally:
        output = finish(run, timeout=60)
    return output


def interrupt(run: subprocess.Popen[str], after: str, settle: float) -> str:
    """:func:`after_line`: SIGINT the command (Ctrl-C)."""
    return after_line(run, after, settle, lambda: run.send_signal(signal.SIGINT))


def kill_node(run: subprocess.Popen[str], after: str, settle: float, params: Path) -> str:
    """:func:`after_line`: SIGKILL the one node process started with the params file
    ``params``."""
    def kill() -> None:
        (victim,) = processes_naming(str(params))
        os.kill(victim, signal.SIGKILL)

    return after_line(run, after, settle, kill)


def environment_of(pid: int) -> dict[str, str]:
    """The environment process ``pid`` started with."""
    raw = Path(f"/proc/{pid}/environ").read_bytes().decode(errors="replace")
    return dict(entry.split("=", 1) for entry in raw.split("\0") if "=" in entry)


@dataclass(frozen=True)
class BagContents:
    """Per topic, each message's stamp (ns; None without one), in log-time order."""

    stamps: dict[str, list[int | None]]

    def count(self) -> int:
        """Messages in the bag."""
        return sum(len(s) for s in self.stamps.values())


def read_with_rosbags(bag: Path) -> BagContents:
    """Every message of ``bag``, deserialized by rosbags."""
    stamps: dict[str, list[int | None]] = defaultdict(list)
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            _TYPESTORE.deserialize_cdr(raw, connection.msgtype)
            stamps[connection.topic].append(first_stamp_ns(raw, connection.msgtype))
    return BagContents(dict(stamps))


def read_with_mcap(bag: Path) -> BagContents:
    """Every message of ``bag``'s MCAP file, decoded by mcap_ros2."""
    stamps: dict[str, list[int | None]] = defaultdict(list)
    (path,) = bag.glob("*.mcap")
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert schema is not None
            assert decoded is not None
            stamps[channel.topic].append(first_stamp_ns(message.data, schema.name))
    return BagContents(dict(stamps))


def assert_postures_equal(batch: SimResult, recorded: RunData, tolerance: float = 1e-9) -> None:
    """Every robot's recorded odometry posture is the batch run's to ``tolerance`` (m, rad)."""
    for trace in (batch.leader, *(f.car for f in batch.followers)):
        series = recorded.robots[trace.name]
        for axis in ("x", "y", "theta", "phi"):
            np.testing.assert_allclose(getattr(series, axis), getattr(trace.posture, axis),
                                       rtol=0, atol=tolerance, err_msg=f"{trace.name}.{axis}")


def lockstep_equals_batch(scenario_file: Path, out: Path) -> Path:
    """Run ``scenario_file`` in lockstep over DDS into ``out`` (one process), check that it
    ends well and that every robot's recorded posture is the batch run's to 1e-9; return the
    bag."""
    from fwds_bringup.analysis.run_data import read_run
    from fwds_bringup.dds.orchestrator import Status, run
    from fwds_bringup.launch.layout import Layout
    from fwds_bringup.launch.options import RunOptions
    from fwds_bringup.scenario.scenario import load_scenario
    from fwds_kinematics.batch import simulate
    from fwds_sim.wire.contract import RunMode

    scenario = load_scenario(scenario_file)
    result = run(scenario, RunOptions(out, RunMode.LOCKSTEP, domain(), layout=Layout.SINGLE))
    assert result.status is Status.OK
    batch = simulate(scenario.formation, scenario.initial, scenario.timing, scenario.links)
    assert_postures_equal(batch, read_run(out / "bag"))
    return out / "bag"
