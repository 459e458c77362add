"""Many logs at once: verify (or replay) each in a process pool, results as one table."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from objnav.errors import ObjnavError


@dataclass(frozen=True)
class BatchRow:
    log: str
    status: str  # identical, diverged, error
    inputs: int
    outputs: int
    mismatched: int
    missing: int
    extra: int
    first_divergence_ns: int | None
    first_divergence_topic: str
    duration_s: float
    error: str


def verify_one(path: str) -> BatchRow:
    """Replay and verify one log (run in a worker process)."""
    from replay.engine import replay_log, verify
    from replay.reader import LogReader

    try:
        with LogReader(path, quiet=True) as reader:
            result = replay_log(reader)
            report = verify(reader, result)
            duration = (reader.index.end_ns - reader.index.start_ns) / 1e9
    except ObjnavError as err:
        return BatchRow(path, "error", 0, 0, 0, 0, 0, None, "", 0.0, str(err))
    first = report.first
    return BatchRow(
        log=path, status="identical" if report.identical else "diverged",
        inputs=result.inputs, outputs=len(result.outputs),
        mismatched=sum(t.mismatched for t in report.topics),
        missing=sum(t.missing for t in report.topics),
        extra=sum(t.extra for t in report.topics),
        first_divergence_ns=first.log_time_ns if first else None,
        first_divergence_topic=first.topic if first else "",
        duration_s=duration, error="")


def verify_many(paths: Sequence[str | os.PathLike[str]], workers: int = 1,
                progress: Callable[[int], None] | None = None) -> list[BatchRow]:
    """Rows in the order of ``paths``, whatever order the workers finish in."""
    names = [str(p) for p in paths]
    if workers <= 1:
        rows = []
        for name in names:
            rows.append(verify_one(name))
            if progress is not None:
                progress(1)
        return rows
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(verify_one, name) for name in names]
        rows = []
        for future in futures:
            rows.append(future.result())
            if progress is not None:
                progress(1)
    return rows


def write_table(rows: Sequence[BatchRow], path: Path, *, overwrite: bool = False) -> None:
    import polars as pl

    from replay.atomic import atomic_output

    frame = pl.DataFrame([row.__dict__ for row in rows], schema={
        "log": pl.String, "status": pl.String, "inputs": pl.Int64, "outputs": pl.Int64,
        "mismatched": pl.Int64, "missing": pl.Int64, "extra": pl.Int64,
        "first_divergence_ns": pl.Int64, "first_divergence_topic": pl.String,
        "duration_s": pl.Float64, "error": pl.String})
    with atomic_output(path, overwrite=overwrite) as stream:
        frame.write_parquet(stream)
