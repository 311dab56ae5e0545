"""How fast ``fwds sweep`` runs cases, in this process, in 2 workers and on a 2-process Dask
LocalCluster, against the batch engine's own rate on one case, all measured in this one
invocation.

A sweep of the default scenario (40 s at dt 0.01: 4,000 steps of 3 robots) over follower1's
starting x and heading on the four laws, run whole (spec, cases, rows, Parquet) in-process,
with ``--workers 2`` and with ``--dask local:2`` (the cluster's start counted): cases/s,
robot-steps/s, and the time a 10,000-case sweep would take at that rate; beside one case's
batch run alone (the compiled engine), its robot-steps/s.

Writes the "sweep" section of docs/performance.md (``--no-publish``: prints it instead).

    ./fwds-env python benchmarks/bench_sweep.py [--cases N] [--no-publish]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import yaml
from performance_page import publish_or_print, table

from fwds_bringup.scenario.scenario import load_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_bringup.sweep.runner import SweepOptions, sweep
from fwds_bringup.sweep.spec import load_spec
from fwds_kinematics.compiled.engine import Engine, run

LAWS = ["front_point", "cascade", "backstepping", "paper"]
STUDY = 10_000


def _spec(folder: Path, cases: int) -> Path:
    per_law = cases // len(LAWS)
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump({
        "scenario": "default", "controllers": LAWS, "chunk": 100,
        "axes": {"robots.follower1.initial.x": {"grid": [-3.0, 1.0, 5]},
                 "robots.follower1.initial.theta_deg": {"uniform": [-90.0, 90.0]}},
        "samples": {"count": max(1, per_law // 5), "method": "latin", "seed": 1}},
        sort_keys=False))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--no-publish", action="store_true")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    spec = load_spec(_spec(folder, args.cases))
    cases = len(spec.cases())
    scenario = load_scenario(resolve("default"))
    robot_steps = scenario.timing.steps * (1 + len(scenario.formation.followers))
    run(Engine.NUMBA, scenario.formation, scenario.initial, scenario.timing)  # compiled
    alone = []
    for _ in range(20):
        begin = time.perf_counter()
        run(Engine.NUMBA, scenario.formation, scenario.initial, scenario.timing)
        alone.append(time.perf_counter() - begin)
    rows = [["one case, batch engine alone", "-", f"{1 / statistics.median(alone):.0f}",
             f"{robot_steps / statistics.median(alone) / 1e6:.2f}", "-"]]
    for name, options in (("fwds sweep, 1 process", SweepOptions(folder / "one")),
                          ("fwds sweep, --workers 2", SweepOptions(folder / "two", workers=2)),
                          ("fwds sweep, --dask local:2",
                           SweepOptions(folder / "dask", dask="local:2"))):
        begin = time.perf_counter()
        sweep(spec, options)
        seconds = time.perf_counter() - begin
        rows.append([name,
                     f"{cases}", f"{cases / seconds:.0f}",
                     f"{cases * robot_steps / seconds / 1e6:.2f}",
                     f"{STUDY * seconds / cases:.0f}"])
    body = "\n\n".join([
        table(["run", "cases", "cases/s", "M robot-steps/s", f"{STUDY:,} cases (s)"], rows),
        f"The default scenario (40 s at dt 0.01, leader and 2 followers: {robot_steps:,} "
        "robot-steps a case) over follower1's starting x (5) and heading (Latin hypercube) on "
        f"the four laws, {cases} cases in chunks of 100; a sweep's time is the whole run "
        "(cases, rows, Parquet, and the LocalCluster's start) after its first compile. The "
        f"last column is the time a {STUDY:,}-case sweep takes at that rate.",
    ])
    publish_or_print("sweep", body, args.no_publish)


if __name__ == "__main__":
    main()
