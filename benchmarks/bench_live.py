"""What serving a run live to Foxglove costs (``fwds run --live``), alternated in one sitting.

Pairs of runs of the default scenario (leader and 2 followers, one process per node), one
without ``--live`` and one with it and a WebSocket client (a process of its own, speaking
``foxglove.sdk.v1``) subscribed to every topic and reading all it gets, in turn:

- lockstep: steps/s (wall time from the start gate to the end);
- realtime: command latency p50/p99 (the recorder's receive time of a command minus the
  state stamp it answers) and late commands (later than one controller period).

Medians over the pairs, with the with/without ratio of each pair's. Writes the "live" section
of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_live.py [--pairs N] [--steps N] [--realtime-seconds S]
        [--no-publish]
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from bench_dds import scenario
from performance_page import publish_or_print, table

from fwds_bringup.dds.orchestrator import RunResult, Status, run
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import LiveOptions, RunOptions
from fwds_sim.wire.contract import RunMode

SUBPROTOCOL = "foxglove.sdk.v1"


def client(url: str) -> None:
    """The client's side: connect (retrying until the server is up), subscribe to every
    channel, read until the server closes; print how many messages came."""
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect
    from websockets.typing import Subprotocol

    deadline = time.monotonic() + 60.0
    while True:
        try:
            with connect(url, subprotocols=[Subprotocol(SUBPROTOCOL)]) as ws:
                json.loads(ws.recv(timeout=10))  # serverInfo
                channels = json.loads(ws.recv(timeout=10))["channels"]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": i, "channelId": c["id"]} for i, c in enumerate(channels)]}))
                print("subscribed", flush=True)
                received = 0
                try:
                    while True:
                        frame = ws.recv()
                        received += isinstance(frame, bytes) and frame[0] == 1
                except ConnectionClosed:
                    print(f"received {received}", flush=True)
                    return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _run(mode: RunMode, steps: int, out: Path, live: bool) -> tuple[RunResult, int]:
    """A run, with a live server and a reading client if ``live``; the messages the client
    got (0 without)."""
    options = RunOptions(out, mode, layout=Layout.PER_NODE, figures=False)
    if not live:
        return _ended(run(scenario(2, steps), options)), 0
    port = _free_port()
    reader = subprocess.Popen([sys.executable, __file__, "--client", f"ws://127.0.0.1:{port}"],
                              stdout=subprocess.PIPE, text=True)
    try:
        result = _ended(run(scenario(2, steps), RunOptions(
            out, mode, layout=Layout.PER_NODE, figures=False, live=LiveOptions(port=port))))
        said, _ = reader.communicate(timeout=60)
    finally:
        reader.kill()
    if "subscribed" not in said:
        msg = f"the client did not subscribe: {said!r}"
        raise SystemExit(msg)
    return result, int(said.split("received ")[1])


def _ended(result: RunResult) -> RunResult:
    if result.status is not Status.OK or result.recording is None:
        msg = f"a run ended {result.status.value}"
        raise SystemExit(msg)
    return result


def _pairs(pairs: int, measure: Callable[[bool, int], dict[str, float]]
           ) -> dict[bool, list[dict[str, float]]]:
    """``measure(live, index)`` for ``pairs`` pairs, without then with ``--live``."""
    found: dict[bool, list[dict[str, float]]] = {False: [], True: []}
    for index in range(pairs):
        for live in (False, True):
            found[live].append(measure(live, index))
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--realtime-seconds", type=float, default=10.0)
    parser.add_argument("--no-publish", action="store_true")
    parser.add_argument("--client", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.client:
        client(args.client)
        return
    folder = Path(tempfile.mkdtemp(prefix="bench_live_"))

    def lockstep(live: bool, index: int) -> dict[str, float]:
        result, received = _run(RunMode.LOCKSTEP, args.steps,
                                folder / f"lockstep_{index}_{live}", live)
        assert result.recording is not None
        return {"rate": args.steps / result.recording.run_seconds, "received": received,
                "messages": result.recording.messages}

    def realtime(live: bool, index: int) -> dict[str, float]:
        steps = round(args.realtime_seconds / 0.01)
        result, received = _run(RunMode.REALTIME, steps, folder / f"realtime_{index}_{live}",
                                live)
        assert result.summary is not None
        metrics = result.summary.metrics
        latency = metrics["latency"]
        assert isinstance(latency, dict)
        p50, p99, late = latency["p50_ms"], latency["p99_ms"], metrics["missed_deadlines"]
        assert p50 is not None and p99 is not None and late is not None
        return {"p50": p50, "p99": p99, "late": float(late), "received": received}

    locked = _pairs(args.pairs, lockstep)
    timed = _pairs(args.pairs, realtime)

    def median(runs: list[dict[str, float]], key: str) -> float:
        return statistics.median(r[key] for r in runs)

    ratio = statistics.median(w["rate"] / o["rate"]
                              for o, w in zip(locked[False], locked[True], strict=True))
    rows = [["without --live", f"{median(locked[False], 'rate'):.0f}",
             f"{median(timed[False], 'p50'):.2f}", f"{median(timed[False], 'p99'):.2f}",
             f"{median(timed[False], 'late'):.0f}", "-"],
            ["with --live and a client reading every topic",
             f"{median(locked[True], 'rate'):.0f}", f"{median(timed[True], 'p50'):.2f}",
             f"{median(timed[True], 'p99'):.2f}", f"{median(timed[True], 'late'):.0f}",
             f"{median(locked[True], 'received'):.0f} of "
             f"{median(locked[True], 'messages'):.0f}"]]
    body = "\n\n".join([
        table(["run", "lockstep steps/s", "realtime p50 [ms]", "realtime p99 [ms]",
               "realtime late", "lockstep messages the client got"], rows),
        f"Medians of {args.pairs} pairs alternated (without, with): lockstep runs of "
        f"{args.steps} steps and realtime runs of {args.realtime_seconds:g} s of the default "
        "scenario (leader and 2 followers, a process per node); the client is a process of "
        "its own. Lockstep with --live over without, pair by pair: a ratio of "
        f"{ratio:.3f}.",
    ])
    publish_or_print("live", body, args.no_publish)


if __name__ == "__main__":
    main()
