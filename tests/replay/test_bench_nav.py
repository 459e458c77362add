from __future__ import annotations

from pathlib import Path

from replay.bench_nav import PAPER_TABLE_2, run_nav_bench, table


def test_protocol_records_evaluates_and_tabulates(tmp_path: Path) -> None:
    results = run_nav_bench(["random"], ["cup"], 2, tmp_path, workers=1, max_time_s=2.0)
    assert [r.trial.seed for r in results] == [0, 1]
    assert all(Path(r.trial.log).exists() for r in results)
    assert all(not r.success and r.time_s == 2.0 for r in results)
    text = table(results, 2.0)
    assert "| random | cup | 2 | timeout |" in text
    assert "timeout / 50.91 / 0.1" in text  # the paper's row beside ours
    assert PAPER_TABLE_2[("semantic", "teddy bear")] == (89.18, 19.26, 1.0)
