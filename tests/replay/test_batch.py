"""Batch verification of logs given as paths and URLs, on a process pool and on a local Ray."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import fsspec  # type: ignore[import-untyped]
import polars as pl
import pytest

from objnav.cli.main import main
from replay.batch import BatchEngine, verify_many, verify_one, write_table
from replay.errors import ReplayError


@pytest.fixture
def sources(short_sim_log: Path, tmp_path: Path) -> Iterator[list[str]]:
    memory = fsspec.filesystem("memory")
    memory.pipe("/batch-test/short.mcap", short_sim_log.read_bytes())
    yield [str(short_sim_log), "memory://batch-test/short.mcap", str(tmp_path / "missing.mcap"),
           short_sim_log.as_uri()]
    memory.rm("/batch-test", recursive=True)


def test_engines_give_the_same_table(sources: list[str], tmp_path: Path) -> None:
    one_by_one = [verify_one(s) for s in sources]
    assert [r.status for r in one_by_one] == ["identical", "identical", "error", "identical"]
    assert [r.log for r in one_by_one] == sources
    assert "missing.mcap: no such file" in one_by_one[2].error
    pooled = verify_many(sources, workers=2)
    on_ray = verify_many(sources, workers=2, engine=BatchEngine.RAY)
    assert pooled == one_by_one and on_ray == one_by_one
    tables = []
    for name, rows in (("pool", pooled), ("ray", on_ray)):
        write_table(rows, tmp_path / f"{name}.parquet")
        tables.append(pl.read_parquet(tmp_path / f"{name}.parquet"))
    assert tables[0].equals(tables[1]) and tables[0]["log"].to_list() == sources


def test_batch_cli_with_urls(sources: list[str], tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    table = tmp_path / "batch.parquet"
    assert main(["replay", *sources, "--verify", "--workers", "2", "--table", str(table)]) == 1
    assert "3 of 4 logs replay identically" in capsys.readouterr().out
    assert pl.read_parquet(table)["status"].to_list() == ["identical", "identical", "error",
                                                          "identical"]
    assert main(["replay", sources[0], sources[1], "--verify", "--start", "2"]) == 1
    assert "one log at a time" in capsys.readouterr().err


def test_ray_missing_is_a_one_line_error_naming_the_extra(sources: list[str],
                                                          monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # what an environment without Ray gives
    with pytest.raises(ReplayError, match=r"needs Ray, the optional extra objnav\[ray\]"):
        verify_many(sources[:1], engine=BatchEngine.RAY)
    assert main(["replay", *sources[:2], "--verify", "--engine", "ray"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install 'objnav[ray]'" in err
