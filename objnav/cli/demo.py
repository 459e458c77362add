"""`objnav demo`: the main job on the embedded defaults — record a simulated episode in the
default apartment, then report on it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from objnav.cli.args import positive_float


def register(commands: Any) -> None:
    from objnav.policy import Strategy

    parser = commands.add_parser(
        "demo", help="record a simulated episode and report on it",
        description="Runs one closed-loop episode in the default apartment (target cup, the "
                    "paper's semantic search with the default model, seed 1), records it into "
                    "OUT_DIR/demo-N.mcap (a new N each time, nothing is "
                    "overwritten), writes the trajectory as OUT_DIR/demo-N.png, and prints the "
                    "outcome, `objnav info` and `objnav log doctor` of the log.")
    parser.add_argument("--out-dir", type=Path, default=Path("runs"), metavar="DIR")
    parser.add_argument("--target", default="cup")
    parser.add_argument("--strategy", type=Strategy, choices=list(Strategy),
                        default=Strategy.SEMANTIC)
    parser.add_argument("--model", default="default", metavar="MODEL")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--max-time", type=positive_float, default=300.0, metavar="S")
    parser.set_defaults(run=run)


def next_free(out_dir: Path, stem: str) -> Path:
    n = 1
    while (out_dir / f"{stem}-{n}.mcap").exists() or (out_dir / f"{stem}-{n}.png").exists():
        n += 1
    return out_dir / f"{stem}-{n}.mcap"


def run(args: argparse.Namespace) -> int:
    from objnav.cli import info
    from objnav.cli.sim import record_episode
    from recorders.sim.episode import EpisodeConfig
    from replay.doctor import diagnose
    from replay.reader import LogReader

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
    report = diagnose(path)
    verdict = "healthy" if report.healthy else f"{len(report.problems)} problems"
    print(f"\nlog doctor: {verdict} ({report.messages} messages, {len(report.checks)} checks)")
    return 0 if report.healthy else 1
