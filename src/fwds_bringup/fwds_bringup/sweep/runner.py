"""Running a sweep (``fwds sweep``): its cases in chunks, in this process or in ``workers``
local processes, or on Dask (a scheduler's address, or a LocalCluster of N processes), each
chunk a Parquet file of its rows under ``DIR/chunks/`` once it is done,
and ``DIR/results.parquet`` (every row, by case) at the end.

A chunk is written whole or not at all (to a temporary name, then renamed), so an interrupted
sweep keeps every finished chunk and ``resume`` runs only the others: the same rows as an
uninterrupted sweep. ``DIR/sweep.yaml`` holds the spec as run, the package versions and the
seed; a resume refuses a directory whose spec is another. The compiled engine's kernels are
compiled (or loaded from numba's cache) once, before any worker starts: concurrent first
compiles in several processes are a known numba failure.
"""

from __future__ import annotations

import importlib.metadata
import multiprocessing
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from fwds_bringup.sweep.rows import OUTCOMES, outcome
from fwds_bringup.sweep.spec import Case, SweepSpec, spec_document
from fwds_kinematics.compiled.engine import DEFAULT_ENGINE, Engine, run
from fwds_kinematics.errors import ConfigError

RESULTS, CHUNKS, SPEC_FILE = "results.parquet", "chunks", "sweep.yaml"
PACKAGES = ("numpy", "numba", "pyarrow", "rosbags")


LOCAL = "local:"
"""``--dask local:N``: a Dask LocalCluster of N worker processes on this machine's loopback."""


@dataclass(frozen=True)
class SweepOptions:
    """Where and how: ``out``, ``workers`` processes (1: this one), ``resume`` a sweep
    there, the batch ``engine``; ``dask``: a Dask scheduler's address, or ``local:N``."""

    out: Path
    workers: int = 1
    resume: bool = False
    engine: Engine = DEFAULT_ENGINE
    dask: str | None = None

    def __post_init__(self) -> None:
        if self.dask is not None and self.dask.startswith(LOCAL):
            count = self.dask.removeprefix(LOCAL)
            if not (count.isdigit() and int(count) >= 1):
                raise ConfigError("--dask", "--dask", "local:N (N >= 1 workers) or a "
                                  "scheduler's address (tcp://HOST:PORT)", self.dask)


@dataclass(frozen=True)
class SweepResult:
    """What a sweep left: the Parquet file, its rows, those that failed, those run now."""

    results: Path
    rows: int
    failed: int
    ran: int


def run_case(spec: SweepSpec, case: Case, engine: Engine) -> dict[str, Any]:
    """``case``'s row (its error in the row if it cannot run)."""
    row: dict[str, Any] = {"case": case.index, "controller": case.controller,
                           **dict(case.values)}
    try:
        scenario = spec.scenario(case)
        result = run(engine, scenario.formation, scenario.initial, scenario.timing, None,
                     scenario.links)
        row.update(outcome(result, scenario.formation.followers,
                           scenario.convergence_threshold))
        row["error"] = None
    except Exception as error:  # a case that fails is a row with its error, not a lost study
        row.update({key: None for key in OUTCOMES})
        row["error"] = f"{type(error).__name__}: {error}"
    return row


def _chunk_rows(spec: SweepSpec, cases: Sequence[Case], engine: Engine
                ) -> list[dict[str, Any]]:
    return [run_case(spec, case, engine) for case in cases]


def _schema(spec: SweepSpec, sample: Case | None) -> Any:
    """The rows' columns; an axis is a string column if ``sample`` (a case) holds a string
    there."""
    import pyarrow as pa

    axis_types = []
    for path in spec.paths:
        value = dict(sample.values)[path] if sample is not None else 0.0
        axis_types.append(pa.string() if isinstance(value, str) else pa.float64())
    return pa.schema([
        ("case", pa.int64()), ("controller", pa.string()),
        *zip(spec.paths, axis_types, strict=True),
        ("converged", pa.bool_()), ("convergence_time_s", pa.float64()),
        ("rms_position_error_m", pa.float64()), ("final_position_error_m", pa.float64()),
        ("max_abs_nu", pa.float64()), ("max_abs_omega", pa.float64()),
        ("saturation_time_s", pa.float64()), ("blown_up", pa.bool_()),
        ("diverged", pa.bool_()), ("jam_events", pa.int64()), ("posture_lost", pa.int64()),
        ("stale_time_s", pa.float64()), ("rms_slot_error_m", pa.float64()),
        ("max_slot_error_m", pa.float64()), ("final_slot_error_m", pa.float64()),
        ("error", pa.string())])


def _write_chunk(path: Path, rows: list[dict[str, Any]], schema: Any) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = {name: [_typed(row[name], schema.field(name).type) for row in rows]
               for name in schema.names}
    partial = path.with_suffix(".partial")
    pq.write_table(pa.table(columns, schema=schema), partial)
    partial.replace(path)


def _typed(value: Any, kind: Any) -> Any:
    import pyarrow as pa

    if value is None:
        return None
    if pa.types.is_floating(kind):
        return float(value)
    if pa.types.is_integer(kind):
        return int(value)
    return value


def _record(options: SweepOptions, spec: SweepSpec, cases: int) -> None:
    """``sweep.yaml``: the spec as run, its ``cases`` and the versions; a resume checks it is
    the same."""
    document = {"spec": spec_document(spec), "cases": cases,
                "versions": {name: importlib.metadata.version(name) for name in PACKAGES}}
    path = options.out / SPEC_FILE
    if options.resume and path.exists():
        before = yaml.safe_load(path.read_text(encoding="utf-8"))
        if before.get("spec") != document["spec"]:
            raise ConfigError(str(path), "spec", "the spec the sweep there was run with "
                              "(resume only the same sweep)", spec.source)
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")


def sweep(spec: SweepSpec, options: SweepOptions,
          progress: Callable[[int, int, float], None] | None = None) -> SweepResult:
    """Run ``spec``'s cases (see the module); ``progress(done, total, seconds)`` after each
    chunk."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = options.out
    if out.exists() and not options.resume and any(out.iterdir()):
        raise ConfigError(str(out), "--out", "an empty or new directory (or --resume)",
                          sorted(p.name for p in out.iterdir())[:5])
    (out / CHUNKS).mkdir(parents=True, exist_ok=True)
    cases = spec.cases()
    _record(options, spec, len(cases))
    chunks = [cases[i:i + spec.chunk] for i in range(0, len(cases), spec.chunk)]
    paths = [out / CHUNKS / f"chunk-{n:05d}.parquet" for n in range(len(chunks))]
    todo = [n for n, path in enumerate(paths) if not (options.resume and path.exists())]
    schema = _schema(spec, cases[0] if cases else None)
    done = sum(len(chunks[n]) for n in range(len(chunks)) if n not in todo)
    begin = time.perf_counter()
    ran = 0
    if todo:
        run_case(spec, cases[0], options.engine)  # compiled once, before any worker
    for n, rows in _executed(spec, chunks, todo, options):
        _write_chunk(paths[n], rows, schema)
        done, ran = done + len(chunks[n]), ran + len(chunks[n])
        if progress is not None:
            progress(done, len(cases), time.perf_counter() - begin)
    table = pa.concat_tables([pq.read_table(path) for path in paths]) if paths else \
        schema.empty_table()
    results = out / RESULTS
    pq.write_table(table.sort_by("case"), results)
    failed = table.num_rows - table.column("error").null_count
    return SweepResult(results, table.num_rows, failed, ran)


def _executed(spec: SweepSpec, chunks: Sequence[Sequence[Case]], todo: Sequence[int],
              options: SweepOptions) -> Iterator[tuple[int, list[dict[str, Any]]]]:
    """Each chunk of ``todo`` with its rows, as they are done: on Dask, in worker processes,
    or here."""
    if options.dask is not None:
        yield from _on_dask(spec, chunks, todo, options)
    elif options.workers > 1 and len(todo) > 1:
        with multiprocessing.get_context("fork").Pool(options.workers) as pool:
            pending = [(n, pool.apply_async(_chunk_rows, (spec, chunks[n], options.engine)))
                       for n in todo]
            for n, answer in pending:
                yield n, answer.get()
    else:
        for n in todo:
            yield n, _chunk_rows(spec, chunks[n], options.engine)


def _on_dask(spec: SweepSpec, chunks: Sequence[Sequence[Case]], todo: Sequence[int],
             options: SweepOptions) -> Iterator[tuple[int, list[dict[str, Any]]]]:
    """The chunks as Dask tasks (a chunk a task: one costs 0.2-1 ms to schedule), on the
    scheduler at ``options.dask`` or a LocalCluster bound to loopback, without a dashboard."""
    import dask.distributed

    # dask.distributed's functions carry no annotations mypy can check a call against.
    distributed: Any = dask.distributed
    assert options.dask is not None
    cluster = None
    if options.dask.startswith(LOCAL):
        cluster = distributed.LocalCluster(n_workers=int(options.dask.removeprefix(LOCAL)),
                               threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
    client = distributed.Client(cluster if cluster is not None else options.dask)
    try:
        futures = {client.submit(_chunk_rows, spec, chunks[n], options.engine, pure=False): n
                   for n in todo}
        for future in distributed.as_completed(futures):
            yield futures[future], future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def progress_printer(stream: Any = sys.stderr) -> Callable[[int, int, float], None]:
    """Progress as ``done / total cases, rate, ETA``: redrawn in place on a terminal, a line
    per chunk otherwise."""
    terminal = stream.isatty()

    def show(done: int, total: int, seconds: float) -> None:
        rate = done / seconds if seconds > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else 0.0
        line = f"fwds sweep: {done}/{total} cases, {rate:.0f} cases/s, ETA {eta:.0f} s"
        stream.write(("\r" + line + ("\n" if done == total else "")) if terminal
                     else line + "\n")
        stream.flush()

    return show
