"""`objnav demo`: the main job on the embedded defaults — record a simulated episode in the
default apartment, then report on it: its metrics from the log, a verified replay, the log's
health."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli.args import duration, seed, target_class

if TYPE_CHECKING:
    from objnav.cli.args import Commands


def register(commands: Commands) -> None:
    from objnav.strategy import Strategy

    parser = commands.add_parser(
        "demo", help="record a simulated episode and report on it",
        description="Runs one closed-loop episode in the default apartment (target cup, the "
                    "paper's semantic search with the default model, seed 1), records it into "
                    "OUT_DIR/demo-N.mcap (a new N each time, nothing is "
                    "overwritten), writes the trajectory as OUT_DIR/demo-N.png, and prints the "
                    "outcome, `objnav info`, the episode's metrics (`objnav eval episode`), a "
                    "replay of the log verified byte for byte (`objnav replay --verify`) and "
                    "`objnav log doctor`. Exit 0 when the replay is identical and the log "
                    "healthy.")
    parser.add_argument("--out-dir", type=Path, default=Path("runs"), metavar="DIR",
                        help="where the demo's log and picture go")
    parser.add_argument("--target", type=target_class, default="cup", help="COCO class to find")
    parser.add_argument("--strategy", type=Strategy, choices=list(Strategy),
                        default=Strategy.SEMANTIC, help="the search strategy")
    parser.add_argument("--model", default="default", metavar="MODEL",
                        help="the semantic model: a name from datasets/models or a file")
    parser.add_argument("--seed", type=seed, default=1, help="the episode's seed")
    parser.add_argument("--max-time", type=duration, default=300.0, metavar="S",
                        help="episode limit in sim seconds")
    parser.set_defaults(run=run)


def next_free(out_dir: Path, stem: str) -> Path:
    n = 1
    while (out_dir / f"{stem}-{n}.mcap").exists() or (out_dir / f"{stem}-{n}.png").exists():
        n += 1
    return out_dir / f"{stem}-{n}.mcap"


def run(args: argparse.Namespace) -> int:
    from bench.episodes import evaluate_episode
    from objnav.cli import info
    from objnav.cli.sim import record_episode
    from objnav.episode import EpisodeConfig
    from replay.doctor import diagnose
    from replay.engine import replay_log
    from replay.modes import Nodes
    from replay.reader import LogReader
    from replay.verify import check_verifiable, recorded_start, verify

    args.out_dir.mkdir(parents=True, exist_ok=True)
    path = next_free(args.out_dir, "demo")
    config = EpisodeConfig(target=args.target, strategy=args.strategy, seed=args.seed,
                           max_time_s=args.max_time, model=args.model)
    result = record_episode(config, path, force=False, png=None)
    print(f"episode: {config.target} in {config.scene}, strategy {config.strategy.value}, seed "
          f"{config.seed}: {result.summary_line()} ({result.real_time_factor:.1f}x real time)")
    print(f"log: {path}\ntrajectory: {path.with_suffix('.png')}\n")
    with LogReader(path) as reader:
        print("\n".join(info.summary_lines(reader.summary())))
    metrics = evaluate_episode(path)
    outcome = "success" if metrics.success else f"failed ({metrics.cause})"
    print(f"\nmetrics from the log: {outcome}, {metrics.time_s:.1f} s, path "
          f"{metrics.path_length_m:.2f} m (shortest {metrics.shortest_path_m:.2f} m), SPL "
          f"{metrics.spl:.3f}, SoftSPL {metrics.soft_spl:.3f}, {metrics.decisions} decisions, "
          f"{metrics.saved_frames} frames saved on turns")
    with LogReader(path) as reader:
        check_verifiable(reader)
        replayed = replay_log(reader, start_ns=recorded_start(reader))
        verdict_replay = verify(reader, replayed, Nodes.ALL)
    matched = sum(t.matched for t in verdict_replay.topics)
    print(f"replay: {'identical' if verdict_replay.identical else 'DIVERGED'} — SLAM, mapping, "
          f"detection and the decision node re-run from the log, {matched} outputs compared "
          "byte for byte")
    report = diagnose(path)
    verdict = "healthy" if report.healthy else f"{len(report.problems)} problems"
    print(f"log doctor: {verdict} ({report.messages} messages, {len(report.checks)} checks)")
    return 0 if report.healthy and verdict_replay.identical else 1
