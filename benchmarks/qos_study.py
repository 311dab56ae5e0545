"""The QoS of a realtime run across hosts under packet loss: which reliability, history depth
and Fast DDS heartbeat period to ship (docs/performance.md, "QoS under loss").

Each run is ``fwds run`` of the default scenario in realtime with ``--hosts per-robot`` and
``--link-loss follower1=P`` (iptables drops each packet in or out of follower1's host with
probability P), in a process of its own. For each setting and loss it prints follower1's
figures from metrics.json: the command latency p99 (stamp to arrival at the base station),
the posture age p99 and largest (the controller's own report: how old the leader posture it
answered was), the stall (time on stale input, slowing to a stop), whether it converged, and
the time to the start gate. Needs root (network namespaces). Writes the "qos" section of
docs/performance.md (:mod:`performance_page`) unless ``--no-publish`` (then prints it);
``--settings`` picks rows of :data:`SETTINGS` by their index.

    ./fwds-env python benchmarks/qos_study.py [--losses 0,0.05,0.2,0.4] [--seconds 10]
        [--settings 0,1,...] [--no-publish]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import yaml
from performance_page import publish, table

from fwds_bringup.launch.hosts import HEARTBEAT_PERIOD
from fwds_bringup.scenario.shipped import resolve
from fwds_sim.wire.qos import DEFAULT_REALTIME

READY = re.compile(r"all \d+ nodes ready after ([0-9.]+) s")


@dataclass(frozen=True)
class Setting:
    """One QoS setting: how the data topics are read, their depth, the heartbeat (s)."""

    reading: str
    depth: int
    heartbeat: float

    @property
    def label(self) -> str:
        """The table's name for it."""
        return f"{self.reading}, depth {self.depth}, heartbeat {self.heartbeat:g} s"

    @property
    def short(self) -> str:
        """Its name in a sentence."""
        return f"{self.reading} (depth {self.depth}, heartbeat {self.heartbeat:g} s)"

    @property
    def options(self) -> list[str]:
        """Its ``fwds run`` options."""
        return ["--realtime-inputs", self.reading, "--history-depth", str(self.depth),
                "--heartbeat-period", str(self.heartbeat)]


SETTINGS = (
    Setting("reliable", 100, 3.0),
    Setting("reliable", 100, 0.1),
    Setting("reliable", 10, 0.1),
    Setting("reliable", 1, 0.1),
    Setting("best_effort", 10, 3.0),
    Setting("best_effort", 10, 0.1),
    Setting("best_effort", 1, 0.1),
)
"""Fast DDS's heartbeat (3 s) and the shipped one, for each reliability and three depths."""
SHIPPED = Setting(DEFAULT_REALTIME.reading.value, DEFAULT_REALTIME.depth, HEARTBEAT_PERIOD)
"""What ``fwds run`` does without the options."""
HEADER = ["setting", "loss", "command latency p99 (ms)", "posture age p99 (ms)",
          "posture age max (ms)", "stall (s)", "converged", "start gate (s)"]


def scenario(seconds: float, folder: Path) -> Path:
    """The default scenario cut to ``seconds``."""
    document = yaml.safe_load(resolve("default").read_text())
    document["timing"]["duration"] = seconds
    path = folder / "default.yaml"
    path.write_text(yaml.safe_dump(document), encoding="utf-8")
    return path


def _ms(value: float | None) -> str:
    """Seconds as the table shows them in ms: whole from 0.1 s, else to a tenth."""
    return "-" if value is None else f"{value * 1e3:.0f}" if value >= 0.1 else (
        f"{value * 1e3:.1f}")


@dataclass(frozen=True)
class Outcome:
    """Follower1's figures of one run (None: the run failed, ``note`` says how)."""

    latency_p99_ms: float | None = None
    posture_age_p99_s: float | None = None
    posture_age_max_s: float | None = None
    stall_s: float | None = None
    converged: bool | None = None
    final_error_m: float | None = None
    gate_s: float | None = None
    note: str = ""

    @property
    def failed(self) -> bool:
        return self.gate_s is None

    def cells(self) -> list[str]:
        """The table's cells after the setting and the loss."""
        if self.failed:
            return ["failed"] * 6 + [self.note]
        assert self.latency_p99_ms is not None and self.stall_s is not None
        assert self.gate_s is not None
        return [f"{self.latency_p99_ms:.1f}", _ms(self.posture_age_p99_s),
                _ms(self.posture_age_max_s), f"{self.stall_s:.2f}", self._converged(),
                f"{self.gate_s:.1f}", self.note]

    def _converged(self) -> str:
        if self.converged:
            return "yes"
        assert self.final_error_m is not None
        return f"no ({self.final_error_m * 100:.0f} cm)"


def measure(path: Path, setting: Setting, loss: float, out: Path) -> Outcome:
    """One run's figures for follower1."""
    done = subprocess.run(
        [sys.executable, "-m", "fwds_bringup.cli", "run", str(path), "--out", str(out),
         "--overwrite", "--no-figures", "--mode", "realtime", "--hosts", "per-robot",
         "--link-loss", f"follower1={loss}", *setting.options],
        capture_output=True, text=True, check=False, timeout=600)
    ready = READY.search(done.stdout)
    metrics_file = out / "metrics.json"
    if ready is None or not metrics_file.exists():
        said = (done.stderr.strip().splitlines() or [""])[0][:120].replace("|", "/")
        return Outcome(note=f"exit {done.returncode}: {said}" if said else
                       f"exit {done.returncode}")
    metrics = json.loads(metrics_file.read_text())
    follower = metrics["followers"]["follower1"]
    inputs = follower["input"]
    return Outcome(metrics["latency"]["p99_ms"], inputs["posture_age_p99_s"],
                   inputs["posture_age_max_s"], inputs["stale_time_s"], follower["converged"],
                   follower["final_position_error_m"], float(ready.group(1)))


Results = list[tuple[Setting, float, Outcome]]


def _losses(items: list[float]) -> str:
    """``5%``, ``5% and 20%``, ``5%, 20% and 40%``, as the table shows a loss."""
    return _listed([f"{loss:.0%}" for loss in items])


def _listed(items: list[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def findings(results: Results) -> list[str]:
    """What the table shows, worked out from its rows: where follower1 converged, and the
    shipped setting's posture age and stall."""
    settings = list(dict.fromkeys(setting for setting, _, _ in results))
    held, lost = [], []
    for setting in settings:
        off = [loss for s, loss, o in results if s == setting and not o.converged]
        if off:
            lost.append(f"{setting.short} not at {_losses(off)}")
        else:
            held.append(setting.short)
    lines = []
    if held:
        lines.append(f"Follower1 converged at every loss measured with {_listed(held)}"
                     + ("" if not lost else f"; with {_listed(lost)}") + ".")
    else:
        lines.append(f"Follower1 converged at every loss with no setting: {_listed(lost)}.")
    shipped = [(loss, o) for s, loss, o in results if s == SHIPPED and not o.failed]
    if shipped:
        ages = [o.posture_age_p99_s for _, o in shipped if o.posture_age_p99_s is not None]
        stall = max(o.stall_s or 0.0 for _, o in shipped)
        figures = [f"a posture age p99 of at most {_ms(max(ages))} ms"] if ages else []
        figures.append("no stall" if stall == 0.0 else f"a stall of up to {stall:.2f} s")
        lines.append(f"What ships by default, {SHIPPED.short}, had at up to "
                     f"{max(loss for loss, _ in shipped):.0%} loss " + " and ".join(figures)
                     + ".")
    return lines


def body(results: Results, seconds: float) -> str:
    """The section of docs/performance.md: the table as printed and what it shows."""
    notes = any(o.note for _, _, o in results)
    rows = [[setting.label, f"{loss:.0%}", *(o.cells() if notes else o.cells()[:-1])]
            for setting, loss, o in results]
    return "\n\n".join([
        f"Realtime runs of the default scenario cut to {seconds:g} s, with `--hosts per-robot "
        "--link-loss follower1=P` (iptables drops each packet in or out of follower1's host "
        "with probability P), one run each. Follower1's figures: the command latency is the "
        "recorder's receive time on the base station minus the command's stamp; the posture "
        "age is the controller's own report of how old the leader posture it answered was; "
        "the stall is its time on stale input (slowing to a stop).",
        table(HEADER + (["note"] if notes else []), rows),
        " ".join(findings(results)),
    ])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--losses", default="0,0.05,0.2,0.4")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--settings", default=",".join(map(str, range(len(SETTINGS)))),
                        help="which of the settings, by index (default: all)")
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section, do not write docs/performance.md")
    args = parser.parse_args()
    losses = [float(p) for p in args.losses.split(",")]
    settings = [SETTINGS[int(i)] for i in args.settings.split(",")]
    print("| setting | loss | command latency p99 (ms) | posture age p99 (ms) | posture age "
          "max (ms) | stall (s) | converged | start gate (s) | |")
    print("|---|---|---|---|---|---|---|---|---|")
    results: Results = []
    with tempfile.TemporaryDirectory() as folder:
        path = scenario(args.seconds, Path(folder))
        for setting in settings:
            for loss in losses:
                outcome = measure(path, setting, loss, Path(folder) / "run")
                results.append((setting, loss, outcome))
                print(f"| {setting.label} | {loss:.0%} | " + " | ".join(outcome.cells()) + " |",
                      flush=True)
    text = body(results, args.seconds)
    if args.no_publish:
        print(f"\n{text}")
    else:
        publish("qos", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
