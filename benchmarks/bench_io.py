"""Bag write and read throughput (messages/s), the vectorised CDR path beside the per-message
path measured in the same run, and the wall times of ``fwds sim default`` and ``fwds report``.

The default scenario (leader + 2 followers, 40 s at dt 0.01 s) is simulated once. Write:
its fixed-layout topics (clock, odometry, joint states, commands, leader posture) through
rosbags' MCAP writer, each message built by its module over rosbags' kit and serialized (the
per-message path) or packed a topic at a time (:mod:`fwds_sim.wire.cdr`); then the whole bag
(every topic: diagnostics and markers stay per message). Read: the whole bag into run data
(:func:`read_run`), the fixed-layout topics decoded a topic at a time, or every message through
rosbags' ``deserialize_cdr`` (the vectorised path switched off); and the fixed-layout topics
alone. Each figure is the best of ``--repeat`` runs. Then ``./fwds sim default`` and
``./fwds report`` as subprocesses (wall time, best of ``--repeat``). Writes the "io" section
of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_io.py [--repeat N] [--no-cli] [--no-publish]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
from performance_page import publish_or_print, table
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from fwds_bringup.analysis import run_data
from fwds_bringup.bag.batch_writer import fixed_layout_cdr, write_sim_bag
from fwds_bringup.bag.format import ROSBAGS_KIT, TYPESTORE, serialize
from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import SimResult, simulate
from fwds_kinematics.formation import LeaderMotion
from fwds_kinematics.state import DriveInput, Posture
from fwds_sim.wire import cdr
from fwds_sim.wire.car_state import CarState, front_speed
from fwds_sim.wire.clock import clock_message
from fwds_sim.wire.cmd_drive import cmd_drive_message
from fwds_sim.wire.contract import (
    CLOCK_TOPIC,
    CLOCK_TYPE,
    JOINT_STATE_TYPE,
    LEADER_POSTURE_TOPIC,
    ODOMETRY_TYPE,
)
from fwds_sim.wire.joint_states import joint_states_message
from fwds_sim.wire.leader_posture import leader_posture_message
from fwds_sim.wire.odometry import odometry_message

ROOT = Path(__file__).resolve().parent.parent


def _per_message_cdr(result: SimResult, scenario: Any) -> dict[str, list[bytes]]:
    """The fixed-layout topics built and serialized one message at a time (the old path)."""
    kit = ROSBAGS_KIT
    cars = [(result.leader, scenario.formation.leader.robot)] + [
        (f.car, spec.robot) for f, spec in zip(result.followers, scenario.formation.followers,
                                               strict=True)]
    out: dict[str, list[bytes]] = {}
    angles = {trace.name: np.concatenate(([0.0], np.cumsum(
        trace.command.nu[:-1] / robot.wheel_radius * np.diff(result.time)))) for trace, robot
        in cars}
    for k, ns in enumerate(np.rint(result.time * 1e9).astype(np.int64).tolist()):
        out.setdefault(CLOCK_TOPIC, []).append(serialize(clock_message(kit, ns)))
        for trace, robot in cars:
            p, c = trace.posture, trace.command
            state = CarState(Posture(p.x[k], p.y[k], p.theta[k], p.phi[k]),
                             DriveInput(c.nu[k], c.omega[k]), bool(trace.jammed[k]),
                             float(angles[trace.name][k]))
            for topic, message in ((f"/{trace.name}/odom",
                                    odometry_message(kit, trace.name, robot, ns, state)),
                                   (f"/{trace.name}/joint_states",
                                    joint_states_message(kit, robot, ns, state)),
                                   (f"/{trace.name}/cmd_drive",
                                    cmd_drive_message(kit, robot, ns, state.command))):
                out.setdefault(topic, []).append(serialize(message))
            if trace is result.leader:
                speed = front_speed(robot, state.command, float(state.posture.phi),
                                    state.jammed)
                motion = LeaderMotion(state.posture, np.asarray(speed), state.command.omega,
                                      robot.wheelbase, robot.model)
                out.setdefault(LEADER_POSTURE_TOPIC, []).append(serialize(
                    leader_posture_message(kit, robot, ns, motion, state.command,
                                           state.wheel_angle)))
    return out


def _msgtype(topic: str) -> str:
    if topic == CLOCK_TOPIC:
        return CLOCK_TYPE
    return ODOMETRY_TYPE if topic.endswith("/odom") else JOINT_STATE_TYPE


def _write(bag: Path, payloads: Callable[[], dict[str, list[bytes]]]) -> int:
    """Write the fixed-layout topics (built by ``payloads``) interleaved by sample; count."""
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        topics = payloads()
        connections = [(writer.add_connection(topic, _msgtype(topic), typestore=TYPESTORE),
                        messages) for topic, messages in topics.items()]
        samples = len(topics[CLOCK_TOPIC])
        for k in range(samples):
            for connection, messages in connections:
                writer.write(connection, k * 10_000_000, messages[k])
    return samples * len(connections)


def _best(repeat: int, work: Callable[[int], int]) -> tuple[float, int]:
    """Best wall time (s) of ``repeat`` calls of ``work(i)``, and what it returned."""
    times, count = [], 0
    for i in range(repeat):
        start = time.perf_counter()
        count = work(i)
        times.append(time.perf_counter() - start)
    return min(times), count


def _read_fixed(bag: Path, vectorised: bool) -> int:
    """Read the fixed-layout topics of ``bag`` into run-data rows; the messages read."""
    seen = run_data._Collector(bag)  # the reader's own collector: the code measured
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.msgtype in (ODOMETRY_TYPE,
                                                                  JOINT_STATE_TYPE)
                  and seen.wants(c.topic, c.msgtype)]
        count = 0
        for connection, timestamp, raw in reader.messages(connections=wanted):
            seen.take(connection.topic, connection.msgtype, timestamp, raw)
            count += 1
    with _per_message(not vectorised):
        seen.finish()
    return count


def _iterate(bag: Path) -> int:
    """Only iterate the fixed-layout topics' messages with rosbags' Reader; the count."""
    with Reader(bag) as reader:
        wanted = [c for c in reader.connections if c.msgtype in (ODOMETRY_TYPE,
                                                                  JOINT_STATE_TYPE)]
        return sum(1 for _ in reader.messages(connections=wanted))


def _per_message(on: bool) -> Any:
    """A context in which no payload matches its layout (all go through rosbags), if ``on``."""
    def nothing(layout: cdr.Layout, payloads: list[bytes]) -> Any:
        return cdr.records(layout, 0), np.zeros(len(payloads), dtype=np.bool_)

    return mock.patch.object(cdr, "unpack", nothing) if on else contextlib.nullcontext()


def _cli(repeat: int, folder: Path) -> list[list[str]]:
    """Print the best wall times of ``./fwds sim default`` and ``./fwds report`` of its bag;
    the same as the section's rows."""
    fwds = str(ROOT / "fwds")
    alone = {**os.environ, "FWDS_NO_DAEMON": "1"}  # each in its own process, as a user's
    sim, _ = _best(repeat, lambda i: subprocess.run(
        [fwds, "sim", "default", "--out", str(folder / f"cli{i}"), "--overwrite"],
        check=True, capture_output=True, env=alone).returncode)
    report, _ = _best(repeat, lambda i: subprocess.run(
        [fwds, "report", str(folder / "cli0" / "bag"), "--out", str(folder / f"report{i}")],
        check=True, capture_output=True, env=alone).returncode)
    print(f"{'fwds sim default --out D (wall)':<44} {sim:>9.2f} s")
    print(f"{'fwds report D/bag (wall)':<44} {report:>9.2f} s")
    return [["`fwds sim default --out D` (wall)", "", f"{sim:.2f} s", ""],
            ["`fwds report D/bag` (wall)", "", f"{report:.2f} s", ""]]


def body(rows: list[list[str]], counts: tuple[int, int, int, int],
         args: argparse.Namespace) -> str:
    """The section's markdown: the printed figures, their ratios and what they are."""
    samples, total, fixed, read = counts
    return "\n\n".join([
        f"Bag I/O of the default scenario ({samples} samples, {total} messages in the bag, "
        f"{fixed} on the fixed-layout topics, {read} of them read by the analysis) through "
        f"rosbags' MCAP writer and reader: the vectorised CDR (`fwds_sim.wire.cdr`, a topic at "
        f"a time) beside the per-message path in the same run, the ratio per-message time / "
        f"vectorised time, then rosbags' own writer and reader alone"
        + (" and the whole `./fwds` commands (wall time, the vectorised path)"
           if not args.no_cli else "")
        + f"; best of {args.repeat}.",
        table(["case", "per-message", "vectorised", "ratio"], rows),
        f"Measured with `./fwds-env python benchmarks/bench_io.py --repeat {args.repeat}"
        + (" --no-cli" if args.no_cli else "") + "`."])


def main() -> None:
    """Measure, print, and publish the section."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per figure (best kept)")
    parser.add_argument("--no-cli", action="store_true", help="skip the fwds wall times")
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section's markdown instead of writing it")
    args = parser.parse_args()
    rows: list[list[str]] = []
    scenario = load_scenario(resolve("default"))
    result = simulate(scenario.formation, scenario.initial, scenario.timing)
    with tempfile.TemporaryDirectory(prefix="bench_io_") as tmp:
        folder = Path(tmp)
        old_w, fixed = _best(args.repeat, lambda i: _write(
            folder / f"old{i}", lambda: _per_message_cdr(result, scenario)))
        new_w, _ = _best(args.repeat, lambda i: _write(
            folder / f"new{i}", lambda: fixed_layout_cdr(result, scenario.formation)))
        packed = {t: list(m) for t, m in fixed_layout_cdr(result, scenario.formation).items()}
        floor_w, _ = _best(args.repeat, lambda i: _write(folder / f"floor{i}", lambda: packed))
        def whole_bag(i: int) -> int:
            write_sim_bag(result, scenario.formation, scenario.name, scenario.text,
                          folder / f"bag{i}")
            return 0

        bag_w, _ = _best(args.repeat, whole_bag)
        bag = folder / "bag0"
        with Reader(bag) as reader:
            total = reader.message_count
        old_r, read = _best(args.repeat, lambda i: _read_fixed(bag, vectorised=False))
        new_r, _ = _best(args.repeat, lambda i: _read_fixed(bag, vectorised=True))
        floor_r, _ = _best(args.repeat, lambda i: _iterate(bag))

        def whole(vectorised: bool) -> int:
            with _per_message(not vectorised):
                run_data.read_run(bag)
            return 0

        old_run, _ = _best(args.repeat, lambda i: whole(False))
        new_run, _ = _best(args.repeat, lambda i: whole(True))
        print(f"bag I/O, default scenario: {len(result.time)} samples, {total} messages in "
              f"the bag, {fixed} on fixed-layout topics ({read} of them read by the analysis)")
        print(f"{'case':<44} {'per-message':>12} {'vectorised':>12} {'ratio':>7}")

        def row(what: str, count: int, old: float, new: float) -> None:
            print(f"{what:<44} {count / old:>10,.0f}/s {count / new:>10,.0f}/s "
                  f"{old / new:>6.1f}x")
            rows.append([what, f"{count / old:,.0f}/s", f"{count / new:,.0f}/s",
                         f"{old / new:.1f}x"])

        row("write, fixed-layout topics (msg/s)", fixed, old_w, new_w)
        row("read, fixed-layout topics (msg/s)", read, old_r, new_r)
        row("read_run, whole bag (bag msg/s)", total, old_run, new_run)
        print(f"{'write_sim_bag, whole bag (msg/s)':<44} {'':>12} {total / bag_w:>10,.0f}/s")
        print(f"{'rosbags Writer alone, pre-packed (msg/s)':<44} {'':>12} "
              f"{fixed / floor_w:>10,.0f}/s")
        print(f"{'rosbags Reader alone, same topics (msg/s)':<44} {'':>12} "
              f"{read / floor_r:>10,.0f}/s")
        rows += [["write_sim_bag, whole bag (msg/s)", "", f"{total / bag_w:,.0f}/s", ""],
                 ["rosbags Writer alone, pre-packed (msg/s)", "", f"{fixed / floor_w:,.0f}/s",
                  ""],
                 ["rosbags Reader alone, same topics (msg/s)", "", f"{read / floor_r:,.0f}/s",
                  ""]]
        if not args.no_cli:
            rows += _cli(args.repeat, folder)
    markdown = body(rows, (len(result.time), total, fixed, read), args)
    publish_or_print("io", markdown, args.no_publish)


if __name__ == "__main__":
    main()
