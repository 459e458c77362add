"""`objnav bench sim`: the shares of each stage and the brain's cost per rendering cost."""

from __future__ import annotations

from pathlib import Path

from recorders.sim.speed import TARGET_BRAIN_PER_RENDER, SimBenchConfig, run_sim_bench


def test_the_sim_bench_reports_cpu_shares_and_the_brain_per_render(tmp_path: Path) -> None:
    result = run_sim_bench(SimBenchConfig(sim_seconds=1.0, resolutions=((160, 120),),
                                          directory=tmp_path))
    assert [row.full_brain for row in result.rows] == [False, True]
    for row in result.rows:
        cpu = row.result.stage_cpu_s
        assert set(cpu) == {"render", "brain", "record", "physics"}
        assert cpu["render"] > 0 and cpu["brain"] > 0
        assert sum(cpu.values()) <= row.result.cpu_s
        assert row.brain_per_render == cpu["brain"] / cpu["render"]
    ratio = result.full_brain_per_render
    assert ratio is not None and ratio > result.rows[0].brain_per_render  # SLAM and mapping cost
    report = result.report()
    assert "| brain/render |" in report and f"{ratio:.2f} |" in report
    verdict = "ok" if ratio <= TARGET_BRAIN_PER_RENDER else "MISSED"
    assert report.splitlines()[-1].endswith(f"{ratio:.2f} x {verdict}")
