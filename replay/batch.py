"""Many logs at once: verify each on a process pool or on Ray, results as one table.

Logs are paths or URLs (``replay.sources``); each worker fetches its own, except those of a
filesystem that lives in this process (``memory://``), which are fetched here first. Rows come
back in the order the logs were given, whatever order the workers finish in, and are the same
whichever engine ran them.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from objnav.errors import ObjnavError
from replay.cluster import run_on_ray
from replay.modes import RAY_EXTRA, BatchEngine
from replay.sources import IN_PROCESS_SCHEMES, download, fetched, is_local, local_path, scheme_of

__all__ = ["RAY_EXTRA", "BatchEngine", "BatchRow", "verify_many", "verify_one", "write_table"]


@dataclass(frozen=True)
class BatchRow:
    """One log's verification; a value that does not apply (no divergence, no error) is None,
    a null in the --table Parquet, not an empty text."""

    log: str
    status: str  # identical, rounding (identical up to floating-point rounding), diverged, error
    inputs: int
    outputs: int
    mismatched: int
    missing: int
    extra: int
    first_divergence_ns: int | None
    first_divergence_topic: str | None
    duration_s: float
    error: str | None


def _verify_at(location: str, name: str) -> BatchRow:
    """Replay and verify the log at ``location`` (a local path or a URL), reported as ``name``."""
    from replay.engine import replay_log
    from replay.reader import LogReader
    from replay.verify import recorded_start, verify

    try:
        with fetched(location) as path, LogReader(path, quiet=True) as reader:
            result = replay_log(reader, start_ns=recorded_start(reader))
            report = verify(reader, result)
            duration = (reader.index.end_ns - reader.index.start_ns) / 1e9
    except ObjnavError as err:
        message = str(err)
        if location != name:  # name the log as given, not where it was fetched to
            message = message.replace(location, name)
        return BatchRow(name, "error", 0, 0, 0, 0, 0, None, None, 0.0, message)
    first = report.first
    return BatchRow(
        log=name, status=("identical" if report.identical
                          else "rounding" if report.equivalent else "diverged"),
        inputs=result.inputs, outputs=len(result.outputs),
        mismatched=sum(t.mismatched for t in report.topics),
        missing=sum(t.missing for t in report.topics),
        extra=sum(t.extra for t in report.topics),
        first_divergence_ns=first.log_time_ns if first else None,
        first_divergence_topic=first.topic if first else None,
        duration_s=duration, error=None)


def verify_one(source: str) -> BatchRow:
    """Replay and verify one log, given by path or URL."""
    return _verify_at(source, source)


@contextlib.contextmanager
def _dispatchable(names: Sequence[str]) -> Iterator[list[tuple[str, str]]]:
    """(location a worker can read, name as given) per log: local paths made absolute (a worker
    may start elsewhere), in-process URLs fetched into a temporary folder."""
    with tempfile.TemporaryDirectory(prefix="objnav-batch-") as folder:
        jobs = []
        for i, name in enumerate(names):
            if is_local(name):
                jobs.append((str(local_path(name).absolute()), name))
            elif scheme_of(name) in IN_PROCESS_SCHEMES:
                target = Path(folder) / f"{i}.mcap"
                try:
                    download(name, target)
                except ObjnavError:
                    jobs.append((name, name))  # the worker meets the same error and reports it
                    continue
                jobs.append((str(target), name))
            else:
                jobs.append((name, name))
        yield jobs


def _rows_process(jobs: list[tuple[str, str]], workers: int,
                  progress: Callable[[int], None] | None) -> list[BatchRow]:
    rows = []
    if workers <= 1:
        for location, name in jobs:
            rows.append(_verify_at(location, name))
            if progress is not None:
                progress(1)
        return rows
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_verify_at, location, name) for location, name in jobs]
        for future in futures:
            rows.append(future.result())
            if progress is not None:
                progress(1)
    return rows


def _rows_ray(jobs: list[tuple[str, str]], workers: int,
              progress: Callable[[int], None] | None) -> list[BatchRow]:
    return run_on_ray(_verify_at, jobs, workers, BatchRow, progress)


ENGINES: dict[BatchEngine, Callable[[list[tuple[str, str]], int, Callable[[int], None] | None],
                                    list[BatchRow]]] = {
    BatchEngine.PROCESS: _rows_process,
    BatchEngine.RAY: _rows_ray,
}


def verify_many(sources: Sequence[str | os.PathLike[str]], workers: int = 1,
                progress: Callable[[int], None] | None = None,
                engine: BatchEngine = BatchEngine.PROCESS) -> list[BatchRow]:
    """Rows in the order of ``sources``, whatever order the workers finish in."""
    names = [os.fspath(s) for s in sources]
    with _dispatchable(names) as jobs:
        return ENGINES[engine](jobs, workers, progress)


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
