"""The benchmark on a tiny configuration: episodes recorded and evaluated, the table, the rows
as CSV and Parquet, the trajectory pictures, and the command line's checks."""

from __future__ import annotations

import csv
import dataclasses
import math
import statistics
import sys
from pathlib import Path

import pytest

from bench.navigation import (
    GENERATED_FIRST_SEED,
    PAPER_TABLE_2,
    STRATEGIES,
    BenchScene,
    NavBenchConfig,
    NavBenchResult,
    Skipped,
    SkipReason,
    parse_list,
    parse_scenes,
    plan_trials,
    run_nav_bench,
    summary,
    table,
    training_seeds,
    verdicts,
    write_csv,
    write_parquet,
)
from objnav.cli.main import main
from replay.errors import ReplayError
from tests.recorders.sim.scenes import ONE_ROOM, write


@pytest.fixture(scope="module")
def bench(tmp_path_factory: pytest.TempPathFactory) -> tuple[NavBenchConfig, NavBenchResult]:
    folder = tmp_path_factory.mktemp("bench")
    scene = write(folder, ONE_ROOM, "box.toml")
    config = NavBenchConfig(strategies=("random", "oracle"), targets=("cup", "teddy bear"),
                            trials=2, out_dir=folder / "runs", workers=2, max_time_s=25.0,
                            scenes=(BenchScene("box", str(scene)),))
    return config, run_nav_bench(config)


def test_protocol_records_evaluates_and_tabulates(bench: tuple[NavBenchConfig, NavBenchResult]) -> None:
    config, outcome = bench
    results = outcome.results
    assert outcome.skipped == [Skipped("box", "teddy bear", SkipReason.ABSENT)]
    assert [(r.trial.strategy, r.trial.seed) for r in results] == [
        ("random", 0), ("random", 1), ("oracle", 0), ("oracle", 1)]
    assert all(Path(r.trial.log).exists() for r in results)
    oracle = [r for r in results if r.trial.strategy == "oracle"]
    assert all(r.success and r.spl > 0.5 for r in oracle)
    assert all(r.trajectory and r.shortest_m > 0 for r in results)
    text = table(results, config.max_time_s)
    assert "| oracle | cup | 2 |" in text and "| 1.0 |" in text
    assert "paper" in text and "50.91" not in text  # the paper's numbers are for its apartment
    assert "| oracle | 2 | 1.00 |" in summary(results)
    lines = verdicts(results, config.max_time_s)
    assert any(line.startswith("random mostly fails") for line in lines)
    figures = outcome.figures
    assert sorted(p.name for p in figures) == ["trajectories-box-oracle.png",
                                               "trajectories-box-random.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in figures)


def test_rows_round_trip_through_csv_and_parquet(bench: tuple[NavBenchConfig, NavBenchResult],
                                                 tmp_path: Path) -> None:
    import polars as pl

    _, outcome = bench
    results = outcome.results
    write_csv(results, tmp_path / "rows.csv")
    write_parquet(results, tmp_path / "rows.parquet")
    with open(tmp_path / "rows.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    frame = pl.read_parquet(tmp_path / "rows.parquet")
    assert frame.columns[:7] == ["scene", "strategy", "target", "trial", "seed", "success", "time_s"]
    assert frame.to_dicts() == [r.row() for r in results]
    assert [row["strategy"] for row in rows] == [r.trial.strategy for r in results]
    assert [float(row["spl"]) for row in rows] == [round(r.spl, 4) for r in results]
    with pytest.raises(ReplayError, match="exists"):
        write_csv(results, tmp_path / "rows.csv")
    write_csv(results, tmp_path / "rows.csv", overwrite=True)


def test_the_paper_table_is_beside_the_apartment_rows() -> None:
    assert PAPER_TABLE_2[("semantic", "teddy bear")] == (89.18, 19.26, 1.0)
    assert STRATEGIES == ("random", "traversal", "semantic", "semantic-frontier", "oracle")


def test_lists_and_scenes_are_parsed_and_checked() -> None:
    assert parse_list("cup, teddy bear", "--targets") == ("cup", "teddy bear")
    with pytest.raises(ReplayError, match="comma-separated"):
        parse_list("cup,,mouse", "--targets")
    assert [s.label for s in parse_scenes("generated:2")] == [
        f"generated-{GENERATED_FIRST_SEED}", f"generated-{GENERATED_FIRST_SEED + 1}"]
    assert parse_scenes("apartment") == (BenchScene("apartment", "apartment"),)
    for bad in ("generated:0", "generated:1001", "generated:x"):
        with pytest.raises(ReplayError, match=r"an integer in 1\.\.1000"):
            parse_scenes(bad)
    with pytest.raises(ReplayError, match="unknown strategy 'walk'"):
        NavBenchConfig(strategies=("walk",))


def test_the_command_line_refuses_bad_input_in_one_line(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "nav", "--strategies", "semantic,walk"]) == 1
    assert "unknown strategy 'walk'" in capsys.readouterr().err
    existing = tmp_path / "rows.csv"
    existing.write_text("mine")
    assert main(["bench", "nav", "--csv", str(existing), "--out-dir", str(tmp_path)]) == 1
    assert "exists" in capsys.readouterr().err and existing.read_text() == "mine"
    assert main(["bench", "nav", "--targets", "giraffe", "--out-dir", str(tmp_path)]) == 1
    assert "no scene has any of the targets giraffe" in capsys.readouterr().err


def test_the_command_runs_a_tiny_protocol(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = write(tmp_path, ONE_ROOM, "box.toml")
    code = main(["bench", "nav", "--strategies", "oracle", "--targets", "cup", "--trials", "1",
                 "--scenes", str(scene), "--max-time", "25", "--workers", "1",
                 "--out-dir", str(tmp_path / "runs"), "--csv", str(tmp_path / "rows.csv")])
    out = capsys.readouterr().out
    assert code == 0
    assert "| oracle | cup | 1 |" in out and "trajectories:" in out
    assert (tmp_path / "rows.csv").read_text().startswith("scene,strategy,target,trial")


def test_resume_evaluates_whole_logs_and_reruns_the_rest(
        bench: tuple[NavBenchConfig, NavBenchResult]) -> None:
    config, outcome = bench
    first = {r.trial.log: r.row() for r in outcome.results}
    logs = sorted(first)
    truncated = Path(logs[0])
    original = truncated.read_bytes()
    truncated.write_bytes(original[: len(original) // 2])  # an episode cut off mid-run
    try:
        again = run_nav_bench(dataclasses.replace(config, resume=True, workers=1))
        assert again.resumed == len(logs) - 1
        assert [r.trial.log for r in again.results] == [r.trial.log for r in outcome.results]
        assert {r.trial.log: r.row() for r in again.results} == first  # the same numbers
        assert all(r.trajectory for r in again.results)
        other = dataclasses.replace(config, resume=True, max_time_s=20.0, workers=1,
                                    strategies=("oracle",))
        assert run_nav_bench(other).resumed == 0  # recorded with another configuration
    finally:
        if truncated.read_bytes() != original:
            truncated.write_bytes(original)


def test_the_time_from_sighting_to_success_and_its_median(
        bench: tuple[NavBenchConfig, NavBenchResult]) -> None:
    _, outcome = bench
    for r in outcome.results:
        if r.success:  # seen before or when it succeeded, from the first target detection
            assert 0.0 <= r.sighting_to_success_s <= r.time_s
        else:
            assert r.sighting_to_success_s == math.inf
    oracle = sorted(r.sighting_to_success_s for r in outcome.results if r.trial.strategy == "oracle")
    line = next(line for line in summary(outcome.results).splitlines() if "| oracle |" in line)
    assert line.split(" | ")[6] == f"{statistics.median(oracle):.1f}"
    assert "median sighting to success (s)" in summary(outcome.results)


def test_generated_scenes_from_a_seed_never_the_training_seeds(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert training_seeds() == range(1000, 1040)  # the default model's corpus
    assert [s.scene for s in parse_scenes("generated:2", 5000)] == ["generated:5000",
                                                                     "generated:5001"]
    assert len(parse_scenes("generated:5", 995)) == 5  # 995..999: just below
    with pytest.raises(ReplayError, match=r"seeds 995\.\.1000 overlap the default model's "
                                          r"training scenes 1000\.\.1039"):
        parse_scenes("generated:6", 995)
    with pytest.raises(ReplayError, match="only with --scenes generated:K"):
        parse_scenes("apartment", 5000)
    code = main(["bench", "nav", "--scenes", "generated:2", "--seed", "1020",
                 "--out-dir", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1 and "1000..1039" in err
    assert not any(tmp_path.iterdir())  # refused before anything was written


def test_a_target_no_reachable_cell_sees_is_left_out(tmp_path: Path) -> None:
    # generated-3006's teddy bear is seen only through a wall from within the success radius:
    # its episodes could only fail, as they did in every strategy, the oracle's included.
    config = NavBenchConfig(strategies=("oracle",), targets=("cup", "teddy bear"), trials=2,
                            out_dir=tmp_path, workers=1, max_time_s=10.0,
                            scenes=parse_scenes("generated:2", 3005))
    jobs, skipped = plan_trials(config)
    assert skipped == [Skipped("generated-3005", "cup", SkipReason.ABSENT),
                       Skipped("generated-3006", "teddy bear", SkipReason.UNSEEN)]
    assert sorted({(j.scene_label, j.target) for j in jobs}) == [
        ("generated-3005", "teddy bear"), ("generated-3006", "cup")]
    assert "sees the teddy bear" in skipped[1].line() and "wall" in skipped[1].line()
    assert skipped[1].to_json() == {"scene": "generated-3006", "target": "teddy bear",
                                    "reason": "unseen"}
    with pytest.raises(ReplayError, match="no scene has any of the targets teddy bear where"):
        plan_trials(dataclasses.replace(config, targets=("teddy bear",),
                                        scenes=parse_scenes("generated:1", 3006)))


def test_ray_runs_the_same_episodes_as_the_process_pool(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    scene = write(tmp_path, ONE_ROOM, "box.toml")
    tables = []
    for engine in ("process", "ray"):
        # The same out-dir: the rows name the same logs (ray's replace the pool's, --force).
        assert main(["bench", "nav", "--strategies", "oracle", "--targets", "cup",
                     "--trials", "1", "--workers", "1", "--scenes", str(scene),
                     "--max-time", "8", "--engine", engine, "--out-dir", str(tmp_path / "runs"),
                     "--csv", str(tmp_path / f"{engine}.csv"),
                     *(["--force"] if engine == "ray" else [])]) == 0
        tables.append(capsys.readouterr().out.split("trajectories:")[0])
    pool, ray = ((tmp_path / f"{engine}.csv").read_text() for engine in ("process", "ray"))
    assert pool == ray and len(pool.splitlines()) == 2
    assert tables[0] == tables[1].replace(str(tmp_path / "ray.csv"), str(tmp_path / "process.csv"))


def test_ray_missing_is_a_one_line_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # what an environment without Ray gives
    scene = write(tmp_path, ONE_ROOM, "box.toml")
    assert main(["bench", "nav", "--strategies", "oracle", "--targets", "cup", "--trials", "1",
                 "--scenes", str(scene), "--engine", "ray", "--out-dir", str(tmp_path / "runs")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install 'objnav[ray]'" in err


def test_settings_reach_every_episode_and_its_row(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from objnav.episode import EpisodeConfig
    from replay.reader import LogReader

    scene = write(tmp_path, ONE_ROOM, "box.toml")
    code = main(["bench", "nav", "--strategies", "oracle", "--targets", "cup", "--trials", "2",
                 "--scenes", str(scene), "--max-time", "4", "--workers", "1",
                 "--set", "policy_on_map=false", "--set", "oracle.min_pixels=80",
                 "--odometry-noise", "2.5", "--out-dir", str(tmp_path / "runs"),
                 "--csv", str(tmp_path / "rows.csv")])
    out = capsys.readouterr().out
    assert code == 0
    settings = "robot.odom_error_scale=2.5 policy_on_map=false oracle.min_pixels=80"
    assert f"settings: {settings}" in out.split("| strategy |")[0]  # above the table
    logs = sorted((tmp_path / "runs").glob("*.mcap"))
    assert [log.name for log in logs] == ["oracle-cup-0.mcap", "oracle-cup-1.mcap"]
    for seed, log in enumerate(logs):
        with LogReader(log) as reader:
            attached = reader.attachment("config.json")
        assert attached is not None
        config = EpisodeConfig.from_json(attached.decode())
        assert config.seed == seed and not config.policy_on_map
        assert config.oracle.min_pixels == 80 and config.robot.odom_error_scale == 2.5
    with open(tmp_path / "rows.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [row["settings"] for row in rows] == [settings, settings]
    # The SLAM pose's and the odometry's trajectory errors, from each log.
    assert all(0.0 < float(row["slam_ate_m"]) < 0.2 and float(row["odom_ate_m"]) > 0.0
               for row in rows)
    line = next(line for line in out.splitlines() if line.startswith("| oracle | 2 |"))
    errors = [float(r["slam_ate_m"]) for r in rows]
    rms = math.sqrt(statistics.mean(e * e for e in errors))
    assert line.split(" | ")[7] == (f"{statistics.mean(errors):.3f} / {rms:.3f} / "
                                    f"{max(errors):.3f}")
    verdict = next(line for line in out.splitlines() if line.startswith("SLAM ATE RMSE"))
    assert verdict.startswith("SLAM ATE RMSE at most 5 cm for oracle: yes") and \
        f"({rms:.3f} m over 2 episodes; none above it)" in verdict


@pytest.mark.parametrize(("args", "message"), [
    (["--set", "seed=3"], "seed: set by --trials, not --set"),
    (["--set", "strategy=random"], "strategy: set by --strategies"),
    (["--set", "robot.wheels=4"], "unknown setting 'wheels'"),
    (["--set", "policy_on_map=maybe"], "policy_on_map=maybe: expected true or false"),
    (["--set", "robot.odom_noise_per_m=nan"], "not a finite number"),
    (["--set", "mapping"], "'mapping' is not KEY=VALUE"),
    (["--odometry-noise", "-1"], "-1 is out of range"),
])
def test_bad_settings_are_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       args: list[str], message: str) -> None:
    from tests.objnav.cli.test_cli import assert_one_line_error, run

    code, _, err = run(capsys, "bench", "nav", "--out-dir", tmp_path / "runs", *args)
    assert_one_line_error(code, err, message)
    assert code == 2 and not (tmp_path / "runs").exists()
    with pytest.raises(ReplayError, match="the benchmark sets target per episode"):
        NavBenchConfig(settings=(("target", "cup"),))
