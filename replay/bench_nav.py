"""`objnav bench nav`: the paper's protocol (Table 2) in objnav's apartment — every strategy and
target over seeded trials, each episode recorded, evaluated from its log, and tabulated next to
the paper's numbers."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from objnav.policy import Strategy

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


@dataclass(frozen=True)
class Trial:
    strategy: str
    target: str
    seed: int
    log: str
    max_time_s: float


@dataclass(frozen=True)
class TrialResult:
    trial: Trial
    success: bool
    time_s: float
    path_m: float
    spl: float
    soft_spl: float


def run_trial(trial: Trial) -> TrialResult:
    """Record and evaluate one episode (in a worker process)."""
    from recorders.mcap import LogWriter
    from recorders.sim.episode import EpisodeConfig, run_episode
    from replay.evaluate import evaluate_episode

    config = EpisodeConfig(target=trial.target, strategy=Strategy(trial.strategy),
                           seed=trial.seed, max_time_s=trial.max_time_s)
    with LogWriter(trial.log, overwrite=True) as writer:
        run_episode(config, writer)
    metrics = evaluate_episode(Path(trial.log))
    return TrialResult(trial, metrics.success, metrics.time_s, metrics.path_length_m,
                       metrics.spl, metrics.soft_spl)


def run_nav_bench(strategies: Sequence[str], targets: Sequence[str], trials: int,
                  out_dir: Path, workers: int, max_time_s: float = 300.0,
                  progress: Callable[[int], None] | None = None) -> list[TrialResult]:
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [Trial(s, t, seed, str(out_dir / f"{s}-{t.replace(' ', '_')}-{seed}.mcap"), max_time_s)
            for s in strategies for t in targets for seed in range(trials)]
    results: list[TrialResult] = []
    if workers <= 1:
        for job in jobs:
            results.append(run_trial(job))
            if progress:
                progress(1)
        return results
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for result in pool.map(run_trial, jobs):
            results.append(result)
            if progress:
                progress(1)
    return results


def table(results: Sequence[TrialResult], max_time_s: float) -> str:
    lines = ["| strategy | target | trials | mean time (s) | mean distance (m) | success | SPL "
             "| paper: time / distance / success |",
             "|---|---|---|---|---|---|---|---|"]
    groups: dict[tuple[str, str], list[TrialResult]] = {}
    for r in results:
        groups.setdefault((r.trial.strategy, r.trial.target), []).append(r)
    for (strategy, target), rows in groups.items():
        n = len(rows)
        successes = [r for r in rows if r.success]
        mean_time = (f"{sum(r.time_s for r in successes) / len(successes):.1f}"
                     if len(successes) == n else "timeout" if not successes else
                     f"{sum(r.time_s for r in rows) / n:.1f}*")
        paper = PAPER_TABLE_2.get((strategy, target))
        paper_text = "—" if paper is None else (
            f"{'timeout' if paper[0] is None else f'{paper[0]:.2f}'} / {paper[1]:.2f} / {paper[2]:.1f}")
        lines.append(f"| {strategy} | {target} | {n} | {mean_time} | "
                     f"{sum(r.path_m for r in rows) / n:.2f} | {len(successes) / n:.1f} | "
                     f"{sum(r.spl for r in rows) / n:.3f} | {paper_text} |")
    lines.append("")
    lines.append(f"* mean over all trials, failures counted at the {max_time_s:.0f} s limit. "
                 "Open: the traversal, semantic-frontier and oracle strategies are not built yet.")
    return "\n".join(lines)


__all__ = ["PAPER_TABLE_2", "TARGETS", "run_nav_bench", "table"]
