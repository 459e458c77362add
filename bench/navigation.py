"""`objnav bench nav`: the paper's protocol (Table 2) — every strategy and target over seeded
trials, each episode recorded, evaluated from its log, and tabulated next to the paper's
numbers; one row per episode for CSV or Parquet, and a picture of the trajectories per strategy
(the paper's Figure 11).

Variants (``--variant NAME:KEY=VALUE,...``, ``--loops map,odometry``) run every episode once
per variant from the same start, each variant's settings after the common ones, its logs and
pictures in ``out_dir/NAME``; the report then sets the variants side by side per strategy and
says whether the first is no lower than each other on success and SPL."""

from __future__ import annotations

import csv
import io
import math
import re
import statistics
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING

from bench.paired import paired_differences, paired_table
from objnav.messages import Topic
from objnav.policy import Strategy
from replay.batch import BatchEngine
from replay.errors import ReplayError

if TYPE_CHECKING:
    from objnav.episode import EpisodeConfig
    from objnav.world.scene import Scene

# Table 2 of the paper: (strategy, target) -> (mean time s or None for timeout, distance m, success)
PAPER_TABLE_2: dict[tuple[str, str], tuple[float | None, float, float]] = {
    ("random", "cup"): (None, 50.91, 0.1),
    ("random", "keyboard"): (None, 51.39, 0.2),
    ("random", "teddy bear"): (None, 53.24, 0.0),
    ("traversal", "cup"): (125.72, 26.93, 0.9),
    ("traversal", "keyboard"): (56.48, 9.81, 1.0),
    ("traversal", "teddy bear"): (188.53, 41.28, 0.7),
    ("semantic", "cup"): (51.34, 12.13, 1.0),
    ("semantic", "keyboard"): (49.82, 8.47, 1.0),
    ("semantic", "teddy bear"): (89.18, 19.26, 1.0),
}
TARGETS = ("cup", "keyboard", "teddy bear", "mouse")
STRATEGIES = tuple(s.value for s in Strategy)
DEFAULT_SCENE = "apartment"
# Generated scenes for --scenes generated:K start at this seed (--seed S picks others): the
# default model was trained on scenes from seed 1000 and is evaluated on scenes from seed 2000,
# so these are unseen.
GENERATED_FIRST_SEED = 3000
MAX_GENERATED_SCENES = 1000
# The model whose training scenes --seed may not pick (what the semantic strategies use).
DEFAULT_MODEL = "default"
# Trajectory points kept per episode for the pictures (every n-th control step).
TRAJECTORY_STRIDE = 5
# The SLAM pose's trajectory error each strategy is held to (RMS over its episodes, m).
SLAM_ATE_TARGET_M = 0.05

ROW_COLUMNS = ("scene", "strategy", "target", "trial", "seed", "success", "time_s", "distance_m",
               "shortest_m", "spl", "soft_spl", "distance_to_goal_m", "cause", "target_seen",
               "decisions", "saved_frames", "slam_ate_m", "odom_ate_m", "settings", "log",
               "variant")
# Settings the benchmark gives each episode itself (its flags name them).
TRIAL_KEYS = ("scene", "target", "strategy", "seed", "max_time_s")
# A variant's name is a folder of out_dir and a label in the tables: short, no spaces.
VARIANT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,31}")
# Folders of out_dir the benchmark writes itself (the generated scenes).
RESERVED_VARIANT_NAMES = ("scenes",)


@dataclass(frozen=True)
class Variant:
    """Settings applied after the common ones to every episode, whose logs and pictures go to
    out_dir/name."""

    name: str
    settings: tuple[tuple[str, str], ...] = ()


# --loops: the policy on the SLAM pose and the /map grid, and on the wheel odometry.
LOOPS: dict[str, Variant] = {
    "map": Variant("map", (("policy_on_map", "true"),)),
    "odometry": Variant("odometry", (("policy_on_map", "false"),)),
}
BOTH_LOOPS = "both"


def variant_name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a variant; None when it can."""
    if not VARIANT_NAME.fullmatch(name):
        return (f"variant name {name!r}: 1 to 32 letters, digits, - and _, starting with a "
                "letter or digit")
    if name in RESERVED_VARIANT_NAMES:
        return f"variant name {name!r}: {name}/ in --out-dir holds the generated scenes"
    return None


def parse_loops(text: str) -> tuple[Variant, ...]:
    """--loops: ``both`` (map, then odometry) or a comma-separated list of map and odometry."""
    names = tuple(LOOPS) if text.strip() == BOTH_LOOPS else parse_list(text, "--loops")
    unknown = [n for n in names if n not in LOOPS]
    if unknown:
        raise ReplayError(f"--loops: unknown loop {unknown[0]!r} (known: {', '.join(LOOPS)}, "
                          f"or {BOTH_LOOPS})")
    if len(set(names)) != len(names):
        raise ReplayError(f"--loops {text!r}: a loop named twice")
    return tuple(LOOPS[n] for n in names)


@dataclass(frozen=True)
class BenchScene:
    label: str  # how tables and file names call it
    scene: str  # what EpisodeConfig.scene takes: a name from datasets/scenes or a path


@dataclass(frozen=True)
class Trial:
    strategy: str
    target: str
    seed: int
    log: str
    max_time_s: float
    scene: str = DEFAULT_SCENE
    scene_label: str = DEFAULT_SCENE
    # --set KEY=VALUE settings applied to the episode's configuration, in order (the common
    # ones, then the variant's).
    settings: tuple[tuple[str, str], ...] = ()
    variant: str = ""  # the variant's name; empty without variants


@dataclass(frozen=True)
class TrialResult:
    trial: Trial
    success: bool
    time_s: float
    path_m: float
    spl: float
    soft_spl: float
    shortest_m: float = math.inf
    distance_to_goal_m: float = math.inf
    cause: str = ""
    target_seen: bool = False
    decisions: int = 0
    saved_frames: int = 0
    trajectory: tuple[tuple[float, float], ...] = ()
    # From the first detection of the target to success; inf when either never came.
    sighting_to_success_s: float = math.inf
    # ATE RMSE (m, SE(3)-aligned) of /slam/pose and of /odom against the ground truth; inf
    # where the log has no such poses.
    slam_ate_m: float = math.inf
    odom_ate_m: float = math.inf

    def row(self) -> dict[str, object]:
        def num(v: float) -> float | None:
            return round(v, 4) if math.isfinite(v) else None

        t = self.trial
        return {"scene": t.scene_label, "strategy": t.strategy, "target": t.target,
                "trial": t.seed, "seed": t.seed, "success": self.success,
                "time_s": num(self.time_s), "distance_m": num(self.path_m),
                "shortest_m": num(self.shortest_m), "spl": num(self.spl),
                "soft_spl": num(self.soft_spl), "distance_to_goal_m": num(self.distance_to_goal_m),
                "cause": self.cause or None, "target_seen": self.target_seen, "decisions": self.decisions,
                "saved_frames": self.saved_frames, "slam_ate_m": num(self.slam_ate_m),
                "odom_ate_m": num(self.odom_ate_m), "settings": describe_settings(t.settings) or None,
                "log": t.log, "variant": t.variant or None}


@dataclass(frozen=True)
class NavBenchConfig:
    strategies: tuple[str, ...] = STRATEGIES
    targets: tuple[str, ...] = TARGETS
    trials: int = 10
    out_dir: Path = Path("runs/bench-nav")
    workers: int = 1
    max_time_s: float = 300.0
    scenes: tuple[BenchScene, ...] = (BenchScene(DEFAULT_SCENE, DEFAULT_SCENE),)
    # Evaluate the episodes whose log in out_dir is whole and was recorded with the same
    # configuration instead of running them again (an interrupted benchmark goes on).
    resume: bool = False
    # Replace logs and pictures already in out_dir (without it they are refused up front).
    overwrite: bool = False
    engine: BatchEngine = BatchEngine.PROCESS
    # --set KEY=VALUE settings applied to every episode's configuration, in order.
    settings: tuple[tuple[str, str], ...] = ()
    # Every episode runs once per variant (none: once, with the common settings alone).
    variants: tuple[Variant, ...] = ()

    def __post_init__(self) -> None:
        for flag, settings in [("--set", self.settings)] + [
                (f"--variant {v.name}:", v.settings) for v in self.variants]:
            for key, value in settings:
                if key.partition(".")[0] in TRIAL_KEYS:
                    raise ReplayError(f"{flag} {key}={value}: the benchmark sets {key} per "
                                      "episode (--strategies, --targets, --scenes, --trials, "
                                      "--max-time)")
        names = [v.name for v in self.variants]
        for name in names:
            problem = variant_name_problem(name)
            if problem is not None:
                raise ReplayError(problem)
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ReplayError(f"variant {twice[0]!r} given twice")
        unknown = [s for s in self.strategies if s not in STRATEGIES]
        if unknown:
            raise ReplayError(f"unknown strategy {unknown[0]!r} (known: {', '.join(STRATEGIES)})")
        if not self.strategies or not self.targets or not self.scenes:
            raise ReplayError("the benchmark needs at least one strategy, target and scene")
        if self.trials <= 0:
            raise ReplayError(f"trials must be positive, got {self.trials}")


class SkipReason(Enum):
    """Why a (scene, target) pair has no episodes."""

    ABSENT = "absent"  # the scene has no such thing
    UNSEEN = "unseen"  # no cell the robot can reach sees it within the success radius


@dataclass(frozen=True)
class Skipped:
    scene: str
    target: str
    reason: SkipReason

    def line(self) -> str:
        if self.reason is SkipReason.ABSENT:
            return f"{self.scene}: no {self.target}, left out"
        return (f"{self.scene}: no cell the robot can reach sees the {self.target} within the "
                "success radius (only through a wall), left out")

    def to_json(self) -> dict[str, str]:
        return {"scene": self.scene, "target": self.target, "reason": self.reason.value}


@dataclass
class NavBenchResult:
    results: list[TrialResult]
    # (scene, target) pairs left out: the scene has no such target, or none an episode reaches.
    skipped: list[Skipped] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    resumed: int = 0  # episodes evaluated from the logs already there


def parse_list(text: str, what: str) -> tuple[str, ...]:
    """A comma-separated list (spaces round the items ignored), with no empty items."""
    items = tuple(item.strip() for item in text.split(","))
    if not items or any(not item for item in items):
        raise ReplayError(f"{what}: {text!r} is not a comma-separated list")
    return items


def training_seeds(model: str = DEFAULT_MODEL) -> range:
    """The seeds of the generated apartments ``model`` was trained on (named by its corpus's
    sources, ``generated-N``), from the lowest to the highest; empty when it names none."""
    from objnav.semantic.errors import SemanticError
    from objnav.semantic.paper import load_model

    try:
        sources = load_model(model).corpus.get("sources", [])
    except SemanticError as err:
        raise ReplayError(f"model {model!r}: {err}") from None
    seeds = [int(name.removeprefix("generated-")) for name in sources
             if isinstance(name, str) and name.removeprefix("generated-").isdigit()]
    return range(min(seeds), max(seeds) + 1) if seeds else range(0)


def parse_scenes(text: str, seed: int | None = None) -> tuple[BenchScene, ...]:
    """``generated:K`` (K generated apartments the model never saw, from seed ``seed``, by
    default GENERATED_FIRST_SEED), or scene names or paths."""
    if text.startswith("generated:"):
        count = text.removeprefix("generated:")
        if not count.isdigit() or not 0 < int(count) <= MAX_GENERATED_SCENES:
            raise ReplayError(f"--scenes {text!r}: K in generated:K must be an integer in "
                              f"1..{MAX_GENERATED_SCENES}")
        first = GENERATED_FIRST_SEED if seed is None else seed
        if first < 0:
            raise ReplayError(f"--seed {first}: seeds of generated scenes are not negative")
        seeds = range(first, first + int(count))
        trained = training_seeds()
        if trained and seeds.start < trained.stop and trained.start < seeds.stop:
            raise ReplayError(f"--seed {first} with --scenes {text}: seeds {seeds.start}.."
                              f"{seeds.stop - 1} overlap the default model's training scenes "
                              f"{trained.start}..{trained.stop - 1}; pick seeds outside them")
        return tuple(BenchScene(f"generated-{s}", f"generated:{s}") for s in seeds)
    if seed is not None:
        raise ReplayError(f"--seed {seed}: only with --scenes generated:K (it picks their seeds)")
    return tuple(BenchScene(Path(name).stem, name) for name in parse_list(text, "--scenes"))


def _materialise(scene: BenchScene, out_dir: Path) -> BenchScene:
    """A generated scene written to ``out_dir/scenes`` (the episodes take a path)."""
    if not scene.scene.startswith("generated:"):
        return scene
    from objnav.world.scene import dump_scene
    from recorders.sim.generator import generate_scene

    seed = int(scene.scene.removeprefix("generated:"))
    folder = out_dir / "scenes"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{scene.label}.toml"
    text = dump_scene(generate_scene(seed))
    if not path.exists() or path.read_text() != text:
        partial = path.with_name(f".{path.name}.partial")
        partial.write_text(text)
        partial.replace(path)
    return BenchScene(scene.label, str(path))


def _load(scene: BenchScene) -> Scene:
    from objnav.world.errors import EpisodeError, SceneError
    from objnav.world.scene import load_scene, resolve_scene

    try:
        return load_scene(resolve_scene(scene.scene))
    except (SceneError, EpisodeError) as err:
        raise ReplayError(f"--scenes {scene.scene}: {err}") from None


def _reachable(scene: BenchScene, loaded: Scene, classes: set[str],
               config: NavBenchConfig) -> set[str]:
    """The targets of ``config`` among ``loaded``'s ``classes`` that an episode can reach: some start pose is
    leavable for a cell within the success radius that sees the target past the walls (the
    shortest-path metric's goal), at the robot radius and success radius the common settings
    give. A target seen only through a wall is left out, as an absent one is: its episodes
    could only end in failure, with no shortest path for SPL."""
    from objnav.world.reachability import free_space
    from objnav.world.starts import target_footprints

    episode = trial_config(Trial(config.strategies[0], config.targets[0], 0, "", config.max_time_s,
                                 scene.scene, scene.label, config.settings, ""))
    space = free_space(loaded, episode.robot.radius_m)
    return {t for t in config.targets if t in classes
            and space.leavable(target_footprints(loaded, t), episode.success_radius_m).any()}


def describe_settings(settings: Sequence[tuple[str, str]]) -> str:
    """The settings as --set gives them, ``k=v k=v``; empty when there are none."""
    return " ".join(f"{key}={value}" for key, value in settings)


def trial_config(trial: Trial) -> EpisodeConfig:
    from objnav.episode import EpisodeConfig
    from replay.settings import apply_setting

    config = EpisodeConfig(scene=trial.scene, target=trial.target,
                           strategy=Strategy(trial.strategy), seed=trial.seed,
                           max_time_s=trial.max_time_s)
    for key, value in trial.settings:
        config = apply_setting(config, key, value)
    return config


def run_trial(trial: Trial) -> TrialResult:
    """Record and evaluate one episode (in a worker process)."""
    from recorders.logwriter import LogWriter
    from recorders.sim.episode import run_episode

    # Checked free (or to be replaced) before the benchmark started.
    with LogWriter(trial.log, overwrite=True) as writer:
        episode = run_episode(trial_config(trial), writer)
    track = [(x, y) for _, x, y in episode.trajectory]
    return _evaluated(trial, track)


def _evaluated(trial: Trial, track: Sequence[tuple[float, float]]) -> TrialResult:
    from bench.episodes import evaluate_episode

    m = evaluate_episode(Path(trial.log))
    path = tuple((round(x, 3), round(y, 3)) for x, y in track[::TRAJECTORY_STRIDE])
    return TrialResult(trial, m.success, m.time_s, m.path_length_m, m.spl, m.soft_spl,
                       m.shortest_path_m, m.distance_to_goal_m, m.cause, m.target_seen,
                       m.decisions, m.saved_frames, path, m.sighting_to_success_s,
                       trajectory_error(Path(trial.log), Topic.SLAM_POSE),
                       trajectory_error(Path(trial.log), Topic.ODOM))


def trajectory_error(log: Path, topic: str) -> float:
    """ATE RMSE (m) of ``topic``'s poses against /ground_truth/pose, SE(3)-aligned (the
    ground truth is in the scene's frame, the estimates in map or odom); inf without them."""
    from objnav.evaluation import AlignmentMethod, EvaluationError
    from objnav.evaluation.associate import associate
    from objnav.evaluation.metrics import absolute_trajectory_error
    from replay.poses import read_poses

    try:
        gt, est = read_poses(log, Topic.GROUND_TRUTH_POSE), read_poses(log, topic)
        matches = associate(gt, est)
        return absolute_trajectory_error(gt, est, matches, AlignmentMethod.SE3).translation_m.rmse
    except (ReplayError, EvaluationError):
        return math.inf


def recorded(trial: Trial) -> TrialResult | None:
    """The trial evaluated from its log, when the log is whole and was recorded with the
    trial's configuration; None when it has to run (again)."""
    from bench.episodes import ground_truth_track, sim_setup
    from replay.reader import LogReader

    if not Path(trial.log).is_file():
        return None
    try:
        with LogReader(trial.log, quiet=True) as reader:
            whole = not reader.warnings
            config, _ = sim_setup(reader, Path(trial.log))
        if not whole or config.to_json() != trial_config(trial).to_json():
            return None
        return _evaluated(trial, ground_truth_track(Path(trial.log)))
    except ReplayError:
        return None


def plan_trials(config: NavBenchConfig) -> tuple[list[Trial], list[Skipped]]:
    """The episodes to run (scene, then strategy, target, trial), and the (scene, target) pairs
    left out because the scene has no such target or no episode can reach it."""
    jobs: list[Trial] = []
    skipped: list[Skipped] = []
    for scene in config.scenes:
        ready = _materialise(scene, config.out_dir)
        loaded = _load(ready)
        classes = {cls for _, cls in loaded.detectables()}
        present = _reachable(ready, loaded, classes, config)
        skipped += [Skipped(scene.label, t, SkipReason.UNSEEN if t in classes
                            else SkipReason.ABSENT) for t in config.targets if t not in present]
        prefix = "" if len(config.scenes) == 1 else f"{scene.label}-"
        # The variants of one episode next to each other: the same seed, so the same start.
        jobs += [Trial(s, t, seed, str(folder / f"{prefix}{s}-{t.replace(' ', '_')}-{seed}.mcap"),
                       config.max_time_s, ready.scene, scene.label, settings, name)
                 for s in config.strategies for t in config.targets if t in present
                 for seed in range(config.trials)
                 for name, folder, settings in _variant_runs(config)]
    if not jobs:
        raise ReplayError(f"no scene has any of the targets {', '.join(config.targets)} where "
                          "the robot can reach a cell that sees it")
    return jobs, skipped


def _variant_runs(config: NavBenchConfig) -> list[tuple[str, Path, tuple[tuple[str, str], ...]]]:
    """(name, folder, settings) of each variant; without variants, one unnamed in out_dir."""
    if not config.variants:
        return [("", config.out_dir, config.settings)]
    return [(v.name, config.out_dir / v.name, config.settings + v.settings)
            for v in config.variants]


def run_nav_bench(config: NavBenchConfig,
                  progress: Callable[[int], None] | None = None) -> NavBenchResult:
    config.out_dir.mkdir(parents=True, exist_ok=True)
    for _, folder, _ in _variant_runs(config):
        folder.mkdir(exist_ok=True)
    planned, skipped = plan_trials(config)
    done: dict[int, TrialResult] = {}
    if config.resume:
        for index, job in enumerate(planned):
            result = recorded(job)
            if result is not None:
                done[index] = result
                if progress:
                    progress(1)
    jobs = [job for index, job in enumerate(planned) if index not in done]
    check_bench_outputs(config, planned, jobs)
    results = ENGINES[config.engine](jobs, config.workers, progress)
    fresh = iter(results)
    ordered = [done[index] if index in done else next(fresh) for index in range(len(planned))]
    outcome = NavBenchResult(ordered, skipped, resumed=len(done))
    outcome.figures = write_figures(ordered, config.out_dir)
    return outcome


def check_bench_outputs(config: NavBenchConfig, planned: Sequence[Trial],
                        jobs: Sequence[Trial]) -> None:
    """Before any episode runs: the logs to record and the pictures to draw may not be there
    already, unless the benchmark replaces them (--force) or goes on in its folder (--resume:
    it records again the episodes whose logs it cannot reuse, and redraws its pictures)."""
    from objnav.outputs import OutputError, check_outputs

    pictures = sorted({figure_path(t, config.out_dir) for t in planned})
    replace = config.overwrite or config.resume
    try:
        check_outputs([Path(job.log) for job in jobs], overwrite=replace)
        check_outputs(pictures, overwrite=replace)
    except OutputError as err:
        raise ReplayError(f"{err} (in --out-dir {config.out_dir}; --resume goes on with the "
                          "benchmark there)") from None


def _run_process(jobs: list[Trial], workers: int,
                 progress: Callable[[int], None] | None) -> list[TrialResult]:
    results: list[TrialResult] = []
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            results.append(run_trial(job))
            if progress:
                progress(1)
    else:
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            for result in pool.map(run_trial, jobs):
                results.append(result)
                if progress:
                    progress(1)
    return results


def _absolute(trial: Trial) -> Trial:
    """The trial with its log and scene file as absolute paths (a Ray worker may start
    elsewhere); scene names from datasets/scenes stay names."""
    scene = Path(trial.scene)
    is_file = scene.suffix == ".toml" or scene.exists()  # as resolve_scene tells them apart
    return replace(trial, log=str(Path(trial.log).absolute()),
                   scene=str(scene.absolute()) if is_file else trial.scene)


def _run_ray(jobs: list[Trial], workers: int,
             progress: Callable[[int], None] | None) -> list[TrialResult]:
    from replay.cluster import run_on_ray

    results = run_on_ray(run_trial, [(_absolute(job),) for job in jobs], workers, TrialResult,
                         progress)
    # The rows name each log and scene as the trials did, whichever engine ran them.
    return [replace(result, trial=job) for job, result in zip(jobs, results, strict=True)]


ENGINES: dict[BatchEngine, Callable[[list[Trial], int, Callable[[int], None] | None],
                                    list[TrialResult]]] = {
    BatchEngine.PROCESS: _run_process,
    BatchEngine.RAY: _run_ray,
}


# --- the table --------------------------------------------------------------------------------

def _mean(values: Sequence[float]) -> float:
    return sum(values) / len(values) if values else math.nan


def _mean_time(rows: Sequence[TrialResult], max_time_s: float) -> tuple[str, float]:
    """The Table-2 time: over the trials when all succeeded, "timeout" when none did, else over
    all trials with the failures at the limit (marked *)."""
    successes = [r for r in rows if r.success]
    if len(successes) == len(rows):
        value = _mean([r.time_s for r in rows])
        return f"{value:.1f}", value
    if not successes:
        return "timeout", math.inf
    value = _mean([r.time_s if r.success else max_time_s for r in rows])
    return f"{value:.1f}*", value


def _causes(rows: Sequence[TrialResult]) -> str:
    counts: dict[str, int] = {}
    for r in rows:
        if not r.success:
            counts[r.cause or "failed"] = counts.get(r.cause or "failed", 0) + 1
    return ", ".join(f"{n} {cause}" for cause, n in sorted(counts.items())) or "—"


def _groups(results: Sequence[TrialResult]) -> dict[tuple[str, str, str], list[TrialResult]]:
    groups: dict[tuple[str, str, str], list[TrialResult]] = {}
    for r in results:
        groups.setdefault((r.trial.scene_label, r.trial.strategy, r.trial.target), []).append(r)
    return groups


def table(results: Sequence[TrialResult], max_time_s: float) -> str:
    """Table 2 in markdown: one row per scene, strategy and target, the paper's numbers beside."""
    scenes = sorted({r.trial.scene_label for r in results})
    lines = [f"settings: {text}" for text in _settings_of(results)]
    if len(scenes) > 1:
        lines.append(f"scenes: {', '.join(scenes)}")
    if lines:
        lines.append("")
    lines += ["| strategy | target | trials | mean time (s) | mean distance (m) | success | SPL "
              "| SoftSPL | failures | paper: time / distance / success |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    merged: dict[tuple[str, str], list[TrialResult]] = {}
    for (_, strategy, target), rows in _groups(results).items():
        merged.setdefault((strategy, target), []).extend(rows)
    order = {s: i for i, s in enumerate(STRATEGIES)}
    for (strategy, target), rows in sorted(merged.items(), key=lambda kv: (
            order.get(kv[0][0], 99), TARGETS.index(kv[0][1]) if kv[0][1] in TARGETS else 99,
            kv[0][1])):
        n = len(rows)
        time_text, _ = _mean_time(rows, max_time_s)
        paper = PAPER_TABLE_2.get((strategy, target)) if scenes == [DEFAULT_SCENE] else None
        paper_text = "—" if paper is None else (
            f"{'timeout' if paper[0] is None else f'{paper[0]:.2f}'} / {paper[1]:.2f} / {paper[2]:.1f}")
        lines.append(f"| {strategy} | {target} | {n} | {time_text} | "
                     f"{_mean([r.path_m for r in rows]):.2f} | {sum(r.success for r in rows) / n:.1f} | "
                     f"{_mean([r.spl for r in rows]):.3f} | {_mean([r.soft_spl for r in rows]):.3f} | "
                     f"{_causes(rows)} | {paper_text} |")
    lines.append("")
    lines.append(f"* mean over all trials, failures counted at the {max_time_s:.0f} s limit.")
    return "\n".join(lines)


def _median_sighting(rows: Sequence[TrialResult]) -> str:
    """The median time from the first sighting of the target to success, over the episodes
    that succeeded after a sighting."""
    times = [r.sighting_to_success_s for r in rows if math.isfinite(r.sighting_to_success_s)]
    return f"{statistics.median(times):.1f}" if times else "—"


def _settings_of(results: Sequence[TrialResult]) -> list[str]:
    """The distinct --set settings of the episodes, as --set gives them ("none" for none)."""
    texts = sorted({describe_settings(r.trial.settings) for r in results})
    return [] if texts == [""] else [text or "none" for text in texts]


def _errors(rows: Sequence[TrialResult], error: Callable[[TrialResult], float]) -> str:
    """Mean, root mean square and largest of the episodes' trajectory errors (m); — when no
    episode has one."""
    values = [error(r) for r in rows if math.isfinite(error(r))]
    return f"{_mean(values):.3f} / {_rms(values):.3f} / {max(values):.3f}" if values else "—"


def _rms(values: Sequence[float]) -> float:
    """The root mean square of the episodes' ATE RMSE: the RMSE over all their poses, were
    every episode as long."""
    return math.sqrt(_mean([v * v for v in values]))



def summary(results: Sequence[TrialResult]) -> str:
    """Per strategy over every target and scene: success, SPL, SoftSPL, mean path, the median
    time from first sighting of the target to success, and the trajectory errors (ATE RMSE:
    mean, root mean square and largest over the episodes) of the SLAM pose and of the wheel
    odometry."""
    lines = [f"settings: {text}" for text in _settings_of(results)]
    lines += ["| strategy | episodes | success | SPL | SoftSPL | mean distance (m) "
              "| median sighting to success (s) | SLAM ATE (m) mean / RMS / max "
              "| odometry ATE (m) mean / RMS / max |",
              "|---|---|---|---|---|---|---|---|---|"]
    for strategy in STRATEGIES:
        rows = [r for r in results if r.trial.strategy == strategy]
        if rows:
            lines.append(f"| {strategy} | {len(rows)} | {sum(r.success for r in rows) / len(rows):.2f} | "
                         f"{_mean([r.spl for r in rows]):.3f} | {_mean([r.soft_spl for r in rows]):.3f} | "
                         f"{_mean([r.path_m for r in rows]):.2f} | {_median_sighting(rows)} | "
                         f"{_errors(rows, lambda r: r.slam_ate_m)} | "
                         f"{_errors(rows, lambda r: r.odom_ate_m)} |")
    return "\n".join(lines)


def verdicts(results: Sequence[TrialResult], max_time_s: float) -> list[str]:
    """How the issue's targets came out, where the strategies they compare were run."""
    by: dict[tuple[str, str], list[TrialResult]] = {}
    for r in results:
        by.setdefault((r.trial.strategy, r.trial.target), []).append(r)
    targets = sorted({t for _, t in by}, key=lambda t: (TARGETS.index(t) if t in TARGETS else 99, t))
    lines = []
    for target in targets:
        semantic = by.get(("semantic", target))
        traversal = by.get(("traversal", target))
        if semantic:
            ok = sum(r.success for r in semantic)
            lines.append(f"semantic succeeds in every trial for {target}: "
                         f"{'yes' if ok == len(semantic) else 'no'} ({ok}/{len(semantic)})")
        if semantic and traversal:
            mine = _mean([r.time_s if r.success else max_time_s for r in semantic])
            theirs = _mean([r.time_s if r.success else max_time_s for r in traversal])
            ratio = mine / theirs if theirs > 0 else math.inf
            lines.append(f"semantic's mean time at most half of traversal's for {target}: "
                         f"{'yes' if ratio <= 0.5 else 'no'} ({mine:.1f} s / {theirs:.1f} s = {ratio:.2f})")
    semantic_all = [r for r in results if r.trial.strategy == "semantic"]
    frontier_all = [r for r in results if r.trial.strategy == "semantic-frontier"]
    if semantic_all and frontier_all:
        a, b = _mean([r.spl for r in frontier_all]), _mean([r.spl for r in semantic_all])
        lines.append(f"semantic-frontier beats semantic on SPL: {'yes' if a > b else 'no'} "
                     f"({a:.3f} against {b:.3f})")
    random_all = [r for r in results if r.trial.strategy == "random"]
    if random_all:
        rate = sum(r.success for r in random_all) / len(random_all)
        lines.append(f"random mostly fails: {'yes' if rate < 0.5 else 'no'} (success {rate:.2f})")
    for strategy in STRATEGIES:
        errors = [r.slam_ate_m for r in results
                  if r.trial.strategy == strategy and math.isfinite(r.slam_ate_m)]
        if errors:
            rms, above = _rms(errors), [e for e in errors if e > SLAM_ATE_TARGET_M]
            tail = (f"{len(above)} above it, the largest {max(above):.3f} m" if above
                    else "none above it")
            lines.append(f"SLAM ATE RMSE at most {SLAM_ATE_TARGET_M * 100:.0f} cm for {strategy}: "
                         f"{'yes' if rms <= SLAM_ATE_TARGET_M else 'no'} ({rms:.3f} m over "
                         f"{len(errors)} episodes; {tail})")
    return lines


# --- variants side by side -------------------------------------------------------------------

def _variant_order(results: Sequence[TrialResult]) -> list[str]:
    """The variants' names in the order the benchmark was given them (its rows are in it)."""
    return list(dict.fromkeys(r.trial.variant for r in results))


@dataclass(frozen=True)
class VariantStats:
    """One strategy under one variant, over every target and scene."""

    variant: str
    episodes: int
    successes: int
    spl: float
    # Median from first sighting to success over the episodes that have one; nan when none.
    median_sighting_s: float
    # (mean, largest) ATE RMSE over the episodes that have one; None when none does.
    slam_ate_m: tuple[float, float] | None
    odom_ate_m: tuple[float, float] | None

    def to_json(self) -> dict[str, object]:
        def num(v: float) -> float | None:
            return round(v, 4) if math.isfinite(v) else None

        def pair(v: tuple[float, float] | None) -> dict[str, float | None] | None:
            return None if v is None else {"mean": num(v[0]), "max": num(v[1])}

        return {"variant": self.variant, "episodes": self.episodes, "successes": self.successes,
                "success": num(self.successes / self.episodes) if self.episodes else None,
                "spl": num(self.spl),
                "median_sighting_to_success_s": num(self.median_sighting_s),
                "slam_ate_m": pair(self.slam_ate_m), "odom_ate_m": pair(self.odom_ate_m)}


@dataclass(frozen=True)
class Comparison:
    """One strategy under every variant; the first is the one the others are measured against."""

    strategy: str
    stats: tuple[VariantStats, ...]

    def no_lower(self, other: VariantStats) -> bool:
        """Whether the first variant's success rate and SPL are no lower than ``other``'s."""
        first = self.stats[0]
        return (first.successes * other.episodes >= other.successes * first.episodes
                and first.spl >= other.spl)

    def to_json(self) -> dict[str, object]:
        first = self.stats[0]
        return {"strategy": self.strategy, "variants": [v.to_json() for v in self.stats],
                "against": [{"variant": other.variant, "no_lower": self.no_lower(other),
                             "success_drop": first.successes - other.successes}
                            for other in self.stats[1:]]}


def _pair(values: Sequence[float]) -> tuple[float, float] | None:
    finite = [v for v in values if math.isfinite(v)]
    return (_mean(finite), max(finite)) if finite else None


def _stats(variant: str, rows: Sequence[TrialResult]) -> VariantStats:
    sightings = [r.sighting_to_success_s for r in rows if math.isfinite(r.sighting_to_success_s)]
    return VariantStats(variant, len(rows), sum(r.success for r in rows),
                        _mean([r.spl for r in rows]),
                        statistics.median(sightings) if sightings else math.nan,
                        _pair([r.slam_ate_m for r in rows]), _pair([r.odom_ate_m for r in rows]))


def comparisons(results: Sequence[TrialResult]) -> list[Comparison]:
    """Per strategy run, its numbers under each variant (in the variants' order)."""
    names = _variant_order(results)
    out = []
    for strategy in STRATEGIES:
        rows = [r for r in results if r.trial.strategy == strategy]
        if rows:
            out.append(Comparison(strategy, tuple(
                _stats(name, [r for r in rows if r.trial.variant == name]) for name in names)))
    return out


def _seconds_text(value: float) -> str:
    return "—" if math.isnan(value) else f"{value:.1f}"


def _ate_text(value: tuple[float, float] | None) -> str:
    return "—" if value is None else f"{value[0]:.3f} / {value[1]:.3f}"


def side_by_side(results: Sequence[TrialResult]) -> str:
    """Per strategy, the variants next to each other: episodes, success, SPL, the median from
    first sighting to success, and the ATE RMSE (mean / largest) of the SLAM pose and of the
    wheel odometry."""
    names = _variant_order(results)
    label = " / ".join(names)
    lines = [f"| strategy | episodes | success: {label} | SPL: {label} "
             f"| median sighting to success (s): {label} "
             f"| SLAM ATE mean / max (m): {' — '.join(names)} "
             f"| odometry ATE mean / max (m): {' — '.join(names)} |",
             "|---|---|---|---|---|---|---|"]
    for c in comparisons(results):
        counts = sorted({v.episodes for v in c.stats})
        lines.append(
            f"| {c.strategy} | {' / '.join(str(n) for n in counts)} "
            f"| {' / '.join(f'{v.successes}/{v.episodes}' for v in c.stats)} "
            f"| {' / '.join(f'{v.spl:.3f}' for v in c.stats)} "
            f"| {' / '.join(_seconds_text(v.median_sighting_s) for v in c.stats)} "
            f"| {' — '.join(_ate_text(v.slam_ate_m) for v in c.stats)} "
            f"| {' — '.join(_ate_text(v.odom_ate_m) for v in c.stats)} |")
    return "\n".join(lines)


def variant_verdicts(results: Sequence[TrialResult]) -> list[str]:
    """Per strategy and each variant after the first: whether the first's success and SPL are
    no lower, and by how many episodes success drops from the first to it."""
    lines = []
    for c in comparisons(results):
        first = c.stats[0]
        for other in c.stats[1:]:
            drop = first.successes - other.successes
            lines.append(f"{first.variant} no lower than {other.variant} on success and SPL "
                         f"for {c.strategy}: {'yes' if c.no_lower(other) else 'no'} (success "
                         f"{first.successes}/{first.episodes} against {other.successes}/"
                         f"{other.episodes}, a drop of {drop}; SPL {first.spl:.3f} against "
                         f"{other.spl:.3f})")
    return lines


def all_verdicts(results: Sequence[TrialResult], max_time_s: float) -> list[str]:
    """The paper's verdicts (per variant, each line led by its name), then the variants'."""
    names = _variant_order(results)
    if names == [""]:
        return verdicts(results, max_time_s)
    lines = [f"{name}: {line}" for name in names
             for line in verdicts([r for r in results if r.trial.variant == name], max_time_s)]
    return (lines + variant_verdicts(results)
            + [d.line() for d in paired_differences(results)])


def report(results: Sequence[TrialResult], max_time_s: float) -> str:
    """What the command prints (ending in a newline): Table 2 and the summary (per variant,
    under its name), the variants side by side, and the verdicts."""
    names = _variant_order(results)
    if names == [""]:
        parts = [table(results, max_time_s), summary(results)]
    else:
        parts = []
        for name in names:
            rows = [r for r in results if r.trial.variant == name]
            parts += [f"## {name}", table(rows, max_time_s), summary(rows)]
        parts += [f"## {' against '.join(names)}, from the same starts", side_by_side(results)]
        differences = paired_differences(results)
        if differences:
            parts.append(paired_table(differences))
    # Blocks apart by a blank line, the verdicts' lines after the last one (as printed
    # before variants came: a blank line even when there are no verdicts).
    return "\n\n".join(parts) + "\n\n" + "".join(f"{line}\n" for line in
                                                  all_verdicts(results, max_time_s))


# --- per-episode rows -------------------------------------------------------------------------

def write_csv(results: Sequence[TrialResult], path: Path, *, overwrite: bool = False) -> None:
    from replay.atomic import atomic_output

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=list(ROW_COLUMNS), lineterminator="\n")
    writer.writeheader()
    for r in results:
        writer.writerow({k: "" if v is None else v for k, v in r.row().items()})
    with atomic_output(path, overwrite=overwrite) as stream:
        stream.write(text.getvalue().encode("utf-8"))


def write_parquet(results: Sequence[TrialResult], path: Path, *, overwrite: bool = False) -> None:
    import polars as pl

    from replay.atomic import atomic_output

    schema = {"scene": pl.String, "strategy": pl.String, "target": pl.String, "trial": pl.Int64,
              "seed": pl.Int64, "success": pl.Boolean, "time_s": pl.Float64,
              "distance_m": pl.Float64, "shortest_m": pl.Float64, "spl": pl.Float64,
              "soft_spl": pl.Float64, "distance_to_goal_m": pl.Float64, "cause": pl.String,
              "target_seen": pl.Boolean, "decisions": pl.Int64, "saved_frames": pl.Int64,
              "slam_ate_m": pl.Float64, "odom_ate_m": pl.Float64, "settings": pl.String,
              "log": pl.String, "variant": pl.String}
    frame = pl.DataFrame([r.row() for r in results], schema=schema)
    with atomic_output(path, overwrite=overwrite) as stream:
        frame.write_parquet(stream)


# --- trajectories (the paper's Figure 11) ------------------------------------------------------

def figure_name(trial: Trial) -> str:
    return f"trajectories-{trial.scene_label}-{trial.strategy}.png"


def figure_path(trial: Trial, out_dir: Path) -> Path:
    """Where the trial's picture goes: out_dir, or its variant's folder there."""
    return (out_dir / trial.variant if trial.variant else out_dir) / figure_name(trial)


def write_figures(results: Sequence[TrialResult], out_dir: Path) -> list[Path]:
    """One PNG per scene and strategy: a floor plan per target with every trial's path (green
    when it succeeded, red when not), the starts as dots and the targets as stars."""
    from objnav.world.scene import load_scene, resolve_scene

    written = []
    by: dict[tuple[str, str, str, str], list[TrialResult]] = {}
    for r in results:
        by.setdefault((r.trial.variant, r.trial.scene_label, r.trial.scene, r.trial.strategy),
                      []).append(r)
    for (variant, _, scene_name, strategy), rows in sorted(by.items(), key=lambda kv: (
            _variant_order(results).index(kv[0][0]), kv[0][1:])):
        scene = load_scene(resolve_scene(scene_name))
        path = figure_path(rows[0].trial, out_dir)
        _figure(scene, strategy if not variant else f"{strategy} ({variant})", rows, path)
        written.append(path)
    return written


def _figure(scene: Scene, title: str, rows: Sequence[TrialResult], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon, Rectangle

    from recorders.sim.plot import ROOM_COLOURS
    from replay.atomic import atomic_output

    targets = sorted({r.trial.target for r in rows},
                     key=lambda t: (TARGETS.index(t) if t in TARGETS else 99, t))
    x0, y0, x1, y1 = scene.bounds()
    width = 2.6 * (x1 - x0) / max(y1 - y0, 1e-6) + 0.6
    figure, axes_row = plt.subplots(1, len(targets), figsize=(max(2.6, width * 1.6) * len(targets), 5.6),
                                    dpi=110, squeeze=False)
    for axes, target in zip(axes_row[0], targets, strict=True):
        for room in scene.rooms:
            axes.add_patch(Rectangle(room.min, room.max[0] - room.min[0], room.max[1] - room.min[1],
                                     facecolor=ROOM_COLOURS.get(room.type.value, "#f4f4f4"),
                                     edgecolor="none"))
        for wall in scene.walls():
            axes.add_patch(Polygon(wall.rect.corners(), closed=True, facecolor="#333333"))
        for furniture in scene.furniture:
            axes.add_patch(Polygon(furniture.footprint.corners(), closed=True, facecolor="#b9a48b",
                                   edgecolor="#7a6650", linewidth=0.4))
        for obj in scene.objects:
            if obj.coco_class == target:
                axes.plot(*obj.center, marker="*", color="#d62728", markersize=12, zorder=5)
        for furniture in scene.furniture:
            if furniture.coco_class == target:
                axes.plot(*furniture.center, marker="*", color="#d62728", markersize=12, zorder=5)
        mine = [r for r in rows if r.trial.target == target]
        for r in mine:
            if not r.trajectory:
                continue
            xs, ys = zip(*r.trajectory, strict=True)
            axes.plot(xs, ys, color="#2ca02c" if r.success else "#d62728", linewidth=0.9, alpha=0.75)
            axes.plot(xs[0], ys[0], "o", color="#1f77b4", markersize=3.5)
        done = sum(r.success for r in mine)
        axes.set_title(f"{target}: {done}/{len(mine)} reached", fontsize=8)
        axes.set_xlim(x0 - 0.3, x1 + 0.3)
        axes.set_ylim(y0 - 0.3, y1 + 0.3)
        axes.set_aspect("equal")
        axes.tick_params(labelsize=6)
    figure.suptitle(f"{title} in {scene.name}", fontsize=9)
    figure.tight_layout()
    with atomic_output(path, overwrite=True) as stream:
        figure.savefig(stream, format="png")
    plt.close(figure)


__all__ = ["BOTH_LOOPS", "DEFAULT_MODEL", "ENGINES", "GENERATED_FIRST_SEED", "LOOPS",
           "PAPER_TABLE_2", "STRATEGIES", "TARGETS", "BenchScene", "Comparison", "NavBenchConfig",
           "NavBenchResult", "Trial", "TrialResult", "Variant", "VariantStats", "all_verdicts",
           "comparisons", "figure_path", "parse_list", "parse_loops", "parse_scenes",
           "plan_trials", "report", "run_nav_bench", "side_by_side", "summary", "table",
           "training_seeds", "variant_name_problem", "variant_verdicts", "verdicts", "write_csv",
           "write_figures", "write_parquet"]
