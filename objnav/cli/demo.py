"""`objnav demo`: the main job on the embedded defaults — record a run, then report on it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(commands: Any) -> None:
    parser = commands.add_parser(
        "demo", help="record a synthetic run and print its summary and health",
        description="Records a short synthetic run into OUT_DIR/demo-N.mcap (a new N each "
                    "time, nothing is overwritten), then prints `objnav info` and "
                    "`objnav log doctor` of it.")
    parser.add_argument("--out-dir", type=Path, default=Path("runs"), metavar="DIR")
    parser.add_argument("--duration", type=float, default=5.0, metavar="S")
    parser.set_defaults(run=run)


def next_free(out_dir: Path, stem: str) -> Path:
    n = 1
    while (out_dir / f"{stem}-{n}.mcap").exists():
        n += 1
    return out_dir / f"{stem}-{n}.mcap"


def run(args: argparse.Namespace) -> int:
    from objnav.cli import info
    from recorders.mcap import LogWriter
    from recorders.synthetic import SyntheticConfig, record_synthetic
    from replay.doctor import diagnose
    from replay.reader import LogReader

    args.out_dir.mkdir(parents=True, exist_ok=True)
    path = next_free(args.out_dir, "demo")
    with LogWriter(path) as writer:
        count = record_synthetic(writer, SyntheticConfig(duration_s=args.duration))
    print(f"recorded {count} messages to {path}\n")
    with LogReader(path) as reader:
        print("\n".join(info.summary_lines(reader.summary())))
    report = diagnose(path)
    verdict = "healthy" if report.healthy else f"{len(report.problems)} problems"
    print(f"\nlog doctor: {verdict} ({report.messages} messages, {len(report.checks)} checks)")
    return 0 if report.healthy else 1
