"""The user's commands end to end, each the whole ``./fwds`` process, with a warm daemon
(``fwds daemon start``) against without it (``FWDS_NO_DAEMON=1``), alternated run by run so
that the machine's drift weighs on both alike: ``fwds sim default`` with and without figures,
``fwds report`` of its bag with and without figures, ``fwds info``. Prints the medians, the
ratio (median of the pairs' ratios) and the goal beside each. The daemon is one of
its own (a temporary socket directory), stopped at the end. Writes the "daemon" section of
docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_daemon.py [--repeats N] [--no-publish]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from performance_page import publish_or_print, table

ROOT = Path(__file__).resolve().parents[1]
FWDS = str(ROOT / "fwds")


def _seconds(argv: list[str], env: dict[str, str]) -> float:
    """Wall seconds of ``./fwds argv`` in ``env``, its output discarded; a daemon that did not
    serve it (it runs only the code it loaded, and says so) fails the measurement."""
    start = time.perf_counter()
    done = subprocess.run([FWDS, *argv], env=env, check=True, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True, timeout=600)
    seconds = time.perf_counter() - start
    if "FWDS_NO_DAEMON" not in env and "daemon" in done.stderr:
        msg = f"the daemon did not serve `fwds {' '.join(argv)}`: {done.stderr.strip()}"
        raise RuntimeError(msg)
    return seconds


def _in_full(label: str, rows: list[list[str]]) -> str:
    """A printed label with its ``...`` spelled out as the command of the row above."""
    if not label.lstrip().startswith("..."):
        return label
    return rows[-1][0].strip("`") + label.lstrip().removeprefix("...")


def body(rows: list[list[str]], repeats: int) -> str:
    """The section's markdown: the printed figures (command, goal, no daemon, daemon, ratio)
    and what they are."""
    return "\n\n".join([
        f"Wall time of each whole `./fwds` command (D: a scratch folder, the bag "
        f"`fwds sim default` wrote) in its own process (`FWDS_NO_DAEMON=1`) and through a warm "
        f"daemon (`fwds daemon start`), alternated run by run, medians of {repeats} pairs; the "
        f"ratio is the median of the pairs' daemon / no-daemon ratios; the goal is the time "
        f"the command should take without the daemon.",
        table(["command", "goal", "no daemon", "daemon", "ratio"], rows),
        f"Measured with `./fwds-env python benchmarks/bench_daemon.py --repeats {repeats}`."])


def main() -> int:
    """Measure, print, and publish the section."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-publish", action="store_true",
                        help="print the section's markdown instead of writing it")
    args = parser.parse_args()
    rows: list[list[str]] = []
    with tempfile.TemporaryDirectory(prefix="fwds-bench-daemon-") as scratch:
        out = Path(scratch)
        (out / "sockets").mkdir(mode=0o700)
        warm = {**os.environ, "FWDS_DAEMON_DIR": str(out / "sockets")}
        warm.pop("FWDS_NO_DAEMON", None)
        alone = {**warm, "FWDS_NO_DAEMON": "1"}
        bag = str(out / "sim" / "bag")
        cases = [
            ("fwds sim default --out D", ["sim", "default", "--out", str(out / "sim"),
                                          "--overwrite"], "1.5 s"),
            ("  ... --no-figures", ["sim", "default", "--out", str(out / "sim"),
                                    "--overwrite", "--no-figures"], "0.6 s"),
            ("fwds report D/bag", ["report", bag, "--out", str(out / "report")], "1.0 s"),
            ("  ... --no-figures", ["report", bag, "--out", str(out / "report"),
                                    "--no-figures"], ""),
            ("fwds info D/bag", ["info", bag], "0.3 s"),
        ]
        subprocess.run([FWDS, "daemon", "start"], env=warm, check=True, timeout=600,
                       stdout=subprocess.DEVNULL)
        try:
            _seconds(cases[1][1], alone)  # the bag the others read; warms the disk cache
            print(f"{'command':<26} {'goal':>6} {'no daemon':>10} {'daemon':>8} {'ratio':>6}")
            for label, argv, goal in cases:
                pairs = [(_seconds(argv, warm), _seconds(argv, alone))
                         for _ in range(args.repeats)]
                served = statistics.median(w for w, _ in pairs)
                own = statistics.median(a for _, a in pairs)
                ratio = statistics.median(w / a for w, a in pairs)
                print(f"{label:<26} {goal:>6} {own:>9.3f}s {served:>7.3f}s {ratio:>6.2f}",
                      flush=True)
                rows.append([f"`{_in_full(label, rows)}`", goal, f"{own:.3f}s",
                             f"{served:.3f}s", f"{ratio:.2f}"])
        finally:
            subprocess.run([FWDS, "daemon", "stop"], env=warm, check=False, timeout=60,
                           stdout=subprocess.DEVNULL)
    markdown = body(rows, args.repeats)
    publish_or_print("daemon", markdown, args.no_publish)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
