"""Variants of the benchmark (--variant, --loops): every episode once per variant from the same
start, each variant's settings in its episodes' configuration, its logs in its own folder, the
side-by-side table and its verdicts, --resume per variant, and the report without variants as
before."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import pytest

from bench.navigation import (
    LOOPS,
    ROW_COLUMNS,
    BenchScene,
    NavBenchConfig,
    Trial,
    TrialResult,
    Variant,
    all_verdicts,
    comparisons,
    parse_loops,
    plan_trials,
    report,
    run_nav_bench,
    side_by_side,
    summary,
    table,
    variant_verdicts,
    verdicts,
)
from bench.paired import paired_differences, paired_table
from objnav.cli.main import build_parser, main
from replay.errors import ReplayError
from tests.objnav.cli.test_cli import assert_one_line_error, run
from tests.recorders.sim.scenes import ONE_ROOM, write

MAP = LOOPS["map"]
ODOMETRY = LOOPS["odometry"]


def result(strategy: str, target: str, seed: int, variant: str, success: bool, spl: float, *,
           sighting: float = math.inf, slam: float = math.inf, odom: float = math.inf,
           settings: tuple[tuple[str, str], ...] = ()) -> TrialResult:
    trial = Trial(strategy, target, seed, f"runs/{variant}/{strategy}-{seed}.mcap", 300.0,
                  settings=settings, variant=variant)
    return TrialResult(trial, success, 50.0 + seed if success else 300.0, 10.0, spl, spl,
                       shortest_m=5.0, cause="" if success else "stuck", target_seen=success,
                       sighting_to_success_s=sighting, slam_ate_m=slam, odom_ate_m=odom)


def synthetic() -> list[TrialResult]:
    """Semantic: the map finds both, the odometry one of two; the oracle: the odometry's SPL a
    little higher. Rows in the benchmark's order (the variants of an episode together)."""
    return [
        result("semantic", "cup", 0, "map", True, 0.5, sighting=10.0, slam=0.03, odom=0.9),
        result("semantic", "cup", 0, "odometry", True, 0.4, sighting=12.0, slam=0.05, odom=1.1),
        result("semantic", "cup", 1, "map", True, 0.7, sighting=14.0, slam=0.05, odom=2.0),
        result("semantic", "cup", 1, "odometry", False, 0.0, slam=0.2, odom=7.5),
        result("oracle", "cup", 0, "map", True, 0.90, sighting=3.0, slam=0.04, odom=0.1),
        result("oracle", "cup", 0, "odometry", True, 0.92, sighting=3.0, slam=0.04, odom=0.1),
    ]


# --- the arguments ---------------------------------------------------------------------------

def test_loops_and_variants_parse_in_the_order_given() -> None:
    parser = build_parser()
    args = parser.parse_args(["bench", "nav", "--loops", "both"])
    assert args.variants == [MAP, ODOMETRY]
    assert MAP.settings == (("policy_on_map", "true"),)
    assert ODOMETRY.settings == (("policy_on_map", "false"),)
    args = parser.parse_args(["bench", "nav", "--loops", "odometry, map", "--variant",
                              "noisy:policy_on_map=false, robot.odom_error_scale=3",
                              "--variant", "plain"])
    assert [v.name for v in args.variants] == ["odometry", "map", "noisy", "plain"]
    assert args.variants[2].settings == (("policy_on_map", "false"),
                                         ("robot.odom_error_scale", "3"))
    assert args.variants[3].settings == ()  # the common settings alone
    assert parser.parse_args(["bench", "nav"]).variants == []
    assert parse_loops("map") == (MAP,)


@pytest.mark.parametrize(("args", "message"), [
    (["--loops", "both", "--variant", "map:policy_on_map=false"], "variant 'map' given twice"),
    (["--variant", "a:policy_on_map=true", "--variant", "a:policy_on_map=false"],
     "variant 'a' given twice"),
    (["--loops", "map,map"], "a loop named twice"),
    (["--loops", "map,slam"], "unknown loop 'slam'"),
    (["--variant", "a b:policy_on_map=false"], "variant name 'a b'"),
    (["--variant", ":policy_on_map=false"], "variant name ''"),
    (["--variant", "policy_on_map=false"], "variant name 'policy_on_map=false'"),
    (["--variant", "scenes:policy_on_map=false"], "holds the generated scenes"),
    (["--variant", "a:mapping"], "'mapping' is not KEY=VALUE"),
    (["--variant", "a:policy_on_map=false,"], "'' is not KEY=VALUE"),
    (["--variant", "a:robot.wheels=4"], "unknown setting 'wheels'"),
    (["--variant", "a:policy_on_map=maybe"], "policy_on_map=maybe: expected true or false"),
    (["--variant", "a:robot.odom_noise_per_m=inf"], "not a finite number"),
    (["--variant", "a:seed=3"], "seed: set by --trials, not --variant"),
    (["--variant", "a:max_time_s=9"], "max_time_s: set by --max-time, not --variant"),
])
def test_bad_variants_are_usage_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                       args: list[str], message: str) -> None:
    code, _, err = run(capsys, "bench", "nav", "--out-dir", tmp_path / "runs", *args)
    assert_one_line_error(code, err, message)
    assert code == 2 and not (tmp_path / "runs").exists()


def test_the_configuration_checks_variants_too() -> None:
    with pytest.raises(ReplayError, match="the benchmark sets target per episode"):
        NavBenchConfig(variants=(Variant("a", (("target", "cup"),)),))
    with pytest.raises(ReplayError, match="variant 'map' given twice"):
        NavBenchConfig(variants=(MAP, Variant("map")))
    with pytest.raises(ReplayError, match=r"variant name '\.\./up'"):
        NavBenchConfig(variants=(Variant("../up"),))


def test_each_episode_runs_once_per_variant_in_its_folder(tmp_path: Path) -> None:
    scene = write(tmp_path, ONE_ROOM, "box.toml")
    config = NavBenchConfig(strategies=("random", "oracle"), targets=("cup",), trials=2,
                            out_dir=tmp_path / "runs", scenes=(BenchScene("box", str(scene)),),
                            settings=(("robot.odom_error_scale", "3"),), variants=(MAP, ODOMETRY))
    trials, _ = plan_trials(config)
    assert [(t.strategy, t.seed, t.variant) for t in trials] == [
        (s, seed, v) for s in ("random", "oracle") for seed in (0, 1) for v in ("map", "odometry")]
    assert trials[1].log == str(tmp_path / "runs" / "odometry" / "random-cup-0.mcap")
    assert trials[1].settings == (("robot.odom_error_scale", "3"), ("policy_on_map", "false"))
    plain, _ = plan_trials(dataclasses.replace(config, variants=()))
    assert [(t.log, t.variant) for t in plain[:1]] == [(str(tmp_path / "runs" / "random-cup-0.mcap"), "")]


# --- real episodes ---------------------------------------------------------------------------

def test_variants_reach_their_episodes_from_the_same_start(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from bench.episodes import ground_truth_track
    from objnav.episode import EpisodeConfig
    from replay.reader import LogReader

    scene = write(tmp_path, ONE_ROOM, "box.toml")
    runs = tmp_path / "runs"
    command = ["bench", "nav", "--strategies", "oracle", "--targets", "cup", "--trials", "1",
               "--scenes", str(scene), "--max-time", "4", "--workers", "1",
               "--odometry-noise", "2.5", "--loops", "both",
               "--variant", "noisy:robot.odom_error_scale=4,policy_on_map=false",
               "--out-dir", str(runs)]
    code = main([*command, "--csv", str(tmp_path / "rows.csv")])
    out = capsys.readouterr().out
    assert code == 0
    expected = {"map": (True, 2.5), "odometry": (False, 2.5), "noisy": (False, 4.0)}
    starts = set()
    for name, (on_map, scale) in expected.items():
        log = runs / name / "oracle-cup-0.mcap"
        with LogReader(log) as reader:
            attached = reader.attachment("config.json")
        assert attached is not None
        config = EpisodeConfig.from_json(attached.decode())
        assert config.policy_on_map is on_map and config.robot.odom_error_scale == scale
        assert config.seed == 0
        starts.add(ground_truth_track(log)[0])
        assert (runs / name / "trajectories-box-oracle.png").read_bytes()[:4] == b"\x89PNG"
    assert len(starts) == 1  # one start for every variant
    assert not list(runs.glob("*.mcap"))  # nothing outside the variants' folders
    with open(tmp_path / "rows.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [row["variant"] for row in rows] == ["map", "odometry", "noisy"]
    assert rows[2]["settings"] == ("robot.odom_error_scale=2.5 robot.odom_error_scale=4 "
                                   "policy_on_map=false")
    assert "## map\n\nsettings: robot.odom_error_scale=2.5 policy_on_map=true\n" in out
    assert "## map against odometry against noisy, from the same starts" in out
    assert "| strategy | episodes | success: map / odometry / noisy |" in out
    assert "map no lower than odometry on success and SPL for oracle:" in out
    assert "map no lower than noisy on success and SPL for oracle:" in out
    assert f"trajectories: {runs / 'odometry' / 'trajectories-box-oracle.png'}" in out
    # Again with --resume: every variant's log reused; the JSON carries the comparison.
    assert main([*command, "--resume", "--json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["resumed"] == 3
    assert [row["variant"] for row in document["rows"]] == ["map", "odometry", "noisy"]
    assert document["variants"] == [
        {"name": "map", "settings": "policy_on_map=true"},
        {"name": "odometry", "settings": "policy_on_map=false"},
        {"name": "noisy", "settings": "robot.odom_error_scale=4 policy_on_map=false"}]
    [oracle] = document["comparison"]
    assert oracle["strategy"] == "oracle"
    assert [v["variant"] for v in oracle["variants"]] == ["map", "odometry", "noisy"]
    assert [a["variant"] for a in oracle["against"]] == ["odometry", "noisy"]
    assert document["verdicts"][-4].startswith("map no lower than odometry")
    assert [(d["first"], d["other"], d["pairs"]) for d in document["paired"]] == [
        ("map", "odometry", 1), ("map", "noisy", 1)]
    assert document["verdicts"][-2].startswith("odometry against map for oracle, paired over 1 episode:")


def test_resume_goes_on_per_variant(tmp_path: Path) -> None:
    scene = write(tmp_path, ONE_ROOM, "box.toml")
    config = NavBenchConfig(strategies=("oracle",), targets=("cup",), trials=1,
                            out_dir=tmp_path / "runs", max_time_s=4.0,
                            scenes=(BenchScene("box", str(scene)),), variants=(MAP, ODOMETRY))
    first = run_nav_bench(config)
    rows = [r.row() for r in first.results]
    assert [row["variant"] for row in rows] == ["map", "odometry"]
    odometry_log = Path(first.results[1].trial.log)
    original = odometry_log.read_bytes()
    odometry_log.write_bytes(original[: len(original) // 2])  # the odometry's cut off
    again = run_nav_bench(dataclasses.replace(config, resume=True))
    assert again.resumed == 1
    assert [r.row() for r in again.results] == rows  # the same numbers, rerun or not
    assert Path(first.results[0].trial.log).read_bytes()  # the map's log kept
    # A variant whose settings changed is recorded again; the other is reused.
    changed = Variant("odometry", (("policy_on_map", "false"), ("oracle.min_pixels", "80")))
    assert run_nav_bench(dataclasses.replace(config, resume=True,
                                             variants=(MAP, changed))).resumed == 1
    with pytest.raises(ReplayError, match="exists"):
        run_nav_bench(config)  # without --resume or --force, the logs are refused


# --- the side-by-side table and its verdicts -------------------------------------------------

def test_the_side_by_side_table_from_synthetic_results() -> None:
    lines = side_by_side(synthetic()).splitlines()
    assert lines[0] == ("| strategy | episodes | success: map / odometry | SPL: map / odometry "
                        "| median sighting to success (s): map / odometry "
                        "| SLAM ATE mean / max (m): map — odometry "
                        "| odometry ATE mean / max (m): map — odometry |")
    assert lines[2] == ("| semantic | 2 | 2/2 / 1/2 | 0.600 / 0.200 | 12.0 / 12.0 "
                        "| 0.040 / 0.050 — 0.125 / 0.200 | 1.450 / 2.000 — 4.300 / 7.500 |")
    assert lines[3] == ("| oracle | 1 | 1/1 / 1/1 | 0.900 / 0.920 | 3.0 / 3.0 "
                        "| 0.040 / 0.040 — 0.040 / 0.040 | 0.100 / 0.100 — 0.100 / 0.100 |")
    assert len(lines) == 4


def test_the_verdicts_say_whether_the_first_variant_is_no_lower() -> None:
    assert variant_verdicts(synthetic()) == [
        "map no lower than odometry on success and SPL for semantic: yes (success 2/2 against "
        "1/2, a drop of 1; SPL 0.600 against 0.200)",
        "map no lower than odometry on success and SPL for oracle: no (success 1/1 against 1/1, "
        "a drop of 0; SPL 0.900 against 0.920)",
    ]
    lines = all_verdicts(synthetic(), 300.0)
    assert lines[0] == "map: semantic succeeds in every trial for cup: yes (2/2)"
    assert "odometry: semantic succeeds in every trial for cup: no (1/2)" in lines
    assert lines[-4:-2] == variant_verdicts(synthetic())
    assert lines[-2:] == [d.line() for d in paired_differences(synthetic())]
    semantic, oracle = comparisons(synthetic())
    assert semantic.to_json()["against"] == [{"variant": "odometry", "no_lower": True,
                                              "success_drop": 1}]
    assert oracle.to_json()["against"] == [{"variant": "odometry", "no_lower": False,
                                            "success_drop": 0}]
    stats = semantic.to_json()["variants"]
    assert isinstance(stats, list) and stats[1] == {
        "variant": "odometry", "episodes": 2, "successes": 1, "success": 0.5, "spl": 0.2,
        "median_sighting_to_success_s": 12.0, "slam_ate_m": {"mean": 0.125, "max": 0.2},
        "odom_ate_m": {"mean": 4.3, "max": 7.5}}
    json.dumps([c.to_json() for c in comparisons(synthetic())])  # JSON as it is


def test_the_slam_verdict_is_the_rms_over_the_episodes_with_the_ones_above_named() -> None:
    # Three episodes at 3 cm and one at 7 cm: RMS 4.36 cm, met, one above 5 cm.
    rows = [result("semantic", "cup", seed, "", True, 0.5, slam=slam)
            for seed, slam in enumerate((0.03, 0.03, 0.03, 0.07))]
    assert verdicts(rows, 300.0)[-1] == ("SLAM ATE RMSE at most 5 cm for semantic: yes (0.044 m "
                                         "over 4 episodes; 1 above it, the largest 0.070 m)")
    rows.append(result("semantic", "cup", 4, "", True, 0.5, slam=0.12))
    assert verdicts(rows, 300.0)[-1].startswith("SLAM ATE RMSE at most 5 cm for semantic: no "
                                                "(0.066 m over 5 episodes; 2 above it")
    assert "| 0.056 / 0.066 / 0.120 |" in summary(rows)
    # Episodes without a SLAM pose (inf) count in neither.
    rows.append(result("semantic", "cup", 5, "", True, 0.5))
    assert "over 5 episodes" in verdicts(rows, 300.0)[-1]


def test_the_report_has_a_table_per_variant_then_the_comparison() -> None:
    results = synthetic()
    on_map, on_odometry = results[0::2], results[1::2]
    assert report(results, 300.0) == (
        f"## map\n\n{table(on_map, 300.0)}\n\n{summary(on_map)}\n\n"
        f"## odometry\n\n{table(on_odometry, 300.0)}\n\n{summary(on_odometry)}\n\n"
        f"## map against odometry, from the same starts\n\n{side_by_side(results)}\n\n"
        f"{paired_table(paired_differences(results))}\n\n"
        + "".join(f"{line}\n" for line in all_verdicts(results, 300.0)))
    assert "| semantic | cup | 2 | 50.5 | 10.00 | 1.0 |" in table(on_map, 300.0)
    assert "| semantic | cup | 2 | 175.0* |" in table(on_odometry, 300.0)  # a failure at the limit


def test_without_variants_the_report_and_rows_are_as_before() -> None:
    results = [dataclasses.replace(r, trial=dataclasses.replace(r.trial, variant=""))
               for r in synthetic()[0::2]]
    before = (table(results, 300.0) + "\n\n" + summary(results) + "\n\n"
              + "".join(f"{line}\n" for line in verdicts(results, 300.0)))
    assert report(results, 300.0) == before
    assert "##" not in before and "no lower" not in before
    assert all_verdicts(results, 300.0) == verdicts(results, 300.0)
    assert ROW_COLUMNS[:-1] == (
        "scene", "strategy", "target", "trial", "seed", "success", "time_s", "distance_m",
        "shortest_m", "spl", "soft_spl", "distance_to_goal_m", "cause", "target_seen",
        "decisions", "saved_frames", "slam_ate_m", "odom_ate_m", "settings", "log")
    assert ROW_COLUMNS[-1] == "variant" and results[0].row()["variant"] is None
    assert list(results[0].row()) == list(ROW_COLUMNS)


def test_ray_runs_the_same_variants_as_the_process_pool(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    scene = write(tmp_path, ONE_ROOM, "box.toml")
    for engine in ("process", "ray"):
        assert main(["bench", "nav", "--strategies", "oracle", "--targets", "cup",
                     "--trials", "1", "--workers", "1", "--scenes", str(scene),
                     "--max-time", "4", "--engine", engine, "--loops", "both",
                     "--out-dir", str(tmp_path / "runs"), "--csv", str(tmp_path / f"{engine}.csv"),
                     *(["--force"] if engine == "ray" else [])]) == 0
    capsys.readouterr()
    pool, ray = ((tmp_path / f"{engine}.csv").read_text() for engine in ("process", "ray"))
    assert pool == ray
    assert [line.rsplit(",", 1)[1] for line in pool.splitlines()] == ["variant", "map", "odometry"]
