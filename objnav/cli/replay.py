"""`objnav replay LOG`: re-run the brain on a log's inputs; `--verify` proves the outputs equal."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import (
    Commands,
    add_json_argument,
    finite_float,
    positive_float,
    seconds,
    target_class,
    workers,
)

if TYPE_CHECKING:
    from replay.changes import Changes
    from replay.reader import LogReader
    from replay.realrun import RealRunConfig

NS_PER_S = 1_000_000_000
# As objnav log cat: times at or above this are absolute UNIX times, below it seconds from the start.
ABSOLUTE_TIME_S = 1e9


def register(commands: Commands) -> None:
    from objnav.strategy import Strategy
    from replay.modes import RAY_EXTRA, BatchEngine, DetectionSource

    parser = commands.add_parser(
        "replay", help="re-run the brain on a log's inputs; --verify compares every output",
        description="Rebuilds the brain from the log alone (config and scene attachments, run "
                    "metadata), feeds it the logged inputs in log-time order on the log's clock "
                    "and collects its outputs. --verify compares them with the logged outputs, "
                    "byte for byte (exit 0 only when identical, or identical up to the "
                    "floating-point rounding of another CPU's vector instructions unless "
                    "--exact); -o writes them to a new log. "
                    "--strategy and --set make a what-if replay; it is open loop: the logged "
                    "images do not follow the new choices. A log without config.json (an "
                    "imported real run) replays on a brain for real data: its logged "
                    "/detections or a learned detector, SLAM, mapping and the strategy for the "
                    "run's target. LOG may be a path or a URL (file://, http(s)://, and what "
                    "fsspec reads).")
    parser.add_argument("logs", nargs="+", metavar="LOG",
                        help="one log, or many with --verify (a batch)")
    parser.add_argument("--verify", action="store_true",
                        help="compare every replayed output with the logged one")
    parser.add_argument("--exact", action="store_true",
                        help="with --verify: accept only byte-for-byte identity, not outputs "
                             "that differ in floating-point rounding only (a log recorded on "
                             "a CPU with other vector instructions)")
    parser.add_argument("-o", "--output", type=Path, default=None, metavar="OUT",
                        help="write the replayed outputs, with the logged inputs, to a new log")
    parser.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    parser.add_argument("--strategy", type=Strategy, choices=list(Strategy), default=None,
                        help="replay with this strategy instead of the logged one")
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="change a setting of the episode configuration, e.g. "
                             "oracle.min_pixels=80 (repeatable)")
    parser.add_argument("--model", default=None, metavar="MODEL",
                        help="replay with this semantic model instead of the logged one")
    parser.add_argument("--target", type=target_class, default=None, metavar="CLASS",
                        help="navigate to this class instead of the run's target")
    add_json_argument(parser, "the verification (a batch: one row per log)")
    parser.add_argument("--nodes", choices=["all", "policy"], default="all",
                        help="policy: re-run only the policy, on the logged detections")
    partial = parser.add_argument_group("partial replay")
    partial.add_argument("--start", type=seconds, default=None, metavar="T",
                         help="outputs from time T on (seconds from the log start, or UNIX "
                              f"seconds when {ABSOLUTE_TIME_S:.0e} or more); the state before T "
                              "is rebuilt from the start, or from the newest snapshot before T")
    partial.add_argument("--snapshots", type=Path, default=None, metavar="DIR",
                         help="a folder of snapshots of the replay's state (read as data: a "
                              "damaged or forged one is passed over with a warning)")
    partial.add_argument("--snapshot-every", type=positive_float, default=None, metavar="S",
                         help="write a snapshot to --snapshots every S seconds of log time")
    real = parser.add_argument_group("imported real runs (logs without config.json)")
    real.add_argument("--detector", type=DetectionSource, choices=list(DetectionSource),
                      default=None,
                      help="where detections come from: the log's /detections (logged, the "
                           "default when it has them), none, or a learned detector on the images")
    real.add_argument("--weights", default=None, metavar="FILE",
                      help="the learned detector's weights (implies --detector torchscript)")
    real.add_argument("--camera-height", type=finite_float(-10.0, 10.0), default=None, metavar="M",
                      help="the camera's height over the base frame (default: from /tf, else 0)")
    real.add_argument("--camera-pitch", type=finite_float(-math.pi / 2, math.pi / 2), default=None,
                      metavar="RAD",
                      help="the camera's downward tilt in radians (0.26 is 15 deg; default: from "
                           "/tf, else 0)")
    real.add_argument("--ground-plane", action="store_true", default=None,
                      help="keep the SLAM pose on the floor (a wheeled robot); off by default")
    batch = parser.add_argument_group("batch")
    batch.add_argument("--workers", type=workers, default=1, metavar="N",
                       help="verify logs on N processes (never more than there are logs)")
    batch.add_argument("--engine", type=BatchEngine, choices=list(BatchEngine),
                       default=BatchEngine.PROCESS,
                       help=f"process, or ray (the optional extra {RAY_EXTRA})")
    batch.add_argument("--table", type=Path, default=None, metavar="FILE",
                       help="write the per-log results as Parquet")
    parser.set_defaults(run=run)


def _finite_settings(settings: tuple[tuple[str, str], ...]) -> tuple[tuple[str, str], ...]:
    """--set values that are numbers must be finite (the configuration types them later)."""
    from replay.errors import ReplayError

    for key, value in settings:
        try:
            number = float(value)
        except ValueError:
            continue
        if not math.isfinite(number):
            raise ReplayError(f"--set {key}={value}: not a finite number")
    return settings


def _changes(args: argparse.Namespace) -> Changes:
    """What ``replay`` changes: every what-if flag."""
    from replay.changes import Changes

    return Changes(args.strategy, _settings(args), args.model, target=args.target,
                   detections=args.detector, weights=args.weights,
                   camera_height_m=args.camera_height, camera_pitch_rad=args.camera_pitch,
                   ground_plane=args.ground_plane)


def _resim_changes(args: argparse.Namespace) -> Changes:
    """What ``resim`` changes: the strategy, settings and model (a sim log has no real-run
    flags, and its target is the episode's)."""
    from replay.changes import Changes

    return Changes(args.strategy, _settings(args), args.model)


def _settings(args: argparse.Namespace) -> tuple[tuple[str, str], ...]:
    from replay.settings import parse_settings

    return _finite_settings(parse_settings(args.settings))


def _start_ns(value: float | None, log_start_ns: int) -> int | None:
    if value is None:
        return None
    if value >= ABSOLUTE_TIME_S:
        return round(value * NS_PER_S)
    return log_start_ns + round(value * NS_PER_S)


def check_replayable(reader: LogReader) -> None:
    """Refuse, in one line, a log that has nothing a replay can rebuild, before the engine
    would take it for something else."""
    from replay.errors import ReplayError

    run = reader.run_metadata()
    source = run.source if run is not None else ""
    if source == "synthetic":
        raise ReplayError(f"{reader.path}: a synthetic recording (objnav record synthetic): its "
                          "outputs were made up with its inputs, by no brain, so there is "
                          "nothing to replay or verify (replay a log of objnav record sim)")
    if source == "sim" and reader.attachment("config.json") is None:
        raise ReplayError(f"{reader.path}: a sim log without its config.json attachment: the "
                          "episode's brain cannot be rebuilt without it (recover it from the "
                          "original log, or record the episode again)")


def run(args: argparse.Namespace) -> int:
    from objnav.outputs import check_outputs
    from replay.errors import ReplayError

    if args.snapshot_every is not None and args.snapshots is None:
        raise ReplayError("--snapshot-every needs --snapshots DIR (where to write them)")
    # Every output before any replay starts; none may be one of the logs read.
    check_outputs([args.output, args.table], overwrite=args.force, inputs=args.logs)
    if len(args.logs) == 1 and args.table is None:
        args.log = args.logs[0]
        return run_one(args)
    if (not args.verify or args.output is not None or not _changes(args).empty
            or args.start is not None or args.snapshots is not None):
        raise ReplayError("several logs: only --verify (with --workers, --engine, --table) is "
                          "supported; replay with changes or from a time one log at a time")
    return run_batch(args)


def run_batch(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from replay.batch import verify_many, write_table

    with tqdm(total=len(args.logs), unit="log", leave=False, disable=None) as bar:
        rows = verify_many(args.logs, min(args.workers, len(args.logs)), progress=bar.update,
                           engine=args.engine)
    if args.table is not None:
        write_table(rows, args.table, overwrite=args.force)
    if args.json:
        fmt.print_json(rows)
    else:
        table = [["log", "status", "outputs", "mismatched", "missing", "extra", "first divergence"]]
        for row in rows:
            first = (f"{row.first_divergence_topic} at {row.first_divergence_ns}"
                     if row.first_divergence_ns is not None else row.error or "")
            table.append([row.log, row.status, str(row.outputs), str(row.mismatched),
                          str(row.missing), str(row.extra), first])
        print("\n".join(fmt.table(table, indent="")))
        identical = sum(row.status == "identical" for row in rows)
        rounding = sum(row.status == "rounding" for row in rows)
        print(f"{identical} of {len(rows)} logs replay identically"
              + (f", {rounding} up to floating-point rounding (status rounding)" if rounding else ""))
    accepted = {"identical"} if args.exact else {"identical", "rounding"}
    return 0 if all(row.status in accepted for row in rows) else 1


def _describe_real(config: RealRunConfig) -> str:
    from replay.realrun import MountSource

    mount = ("a hand-held camera, its own base: /slam/pose is the camera's pose"
             if config.mount is MountSource.CAMERA else
             f"camera {config.camera_height_m:.2f} m up, pitched {config.camera_pitch_rad:.3f} rad "
             f"({config.mount.value})")
    odometry = "" if config.odometry else "; no /odom: still ticks per frame"
    weights = f" {config.weights}" if config.weights else ""
    return (f"real run: {config.strategy.value} search for {config.target!r}, detections "
            f"{config.detections.value}{weights}, {mount}, ground plane "
            f"{'on' if config.ground_plane else 'off'}{odometry}")


def run_one(args: argparse.Namespace) -> int:
    from replay.engine import Snapshots, replay_log
    from replay.errors import ReplayError
    from replay.modes import Nodes
    from replay.reader import LogReader
    from replay.realrun import RealRunConfig
    from replay.sources import fetched, is_local
    from replay.tracking import replayed_tracking
    from replay.verify import check_verifiable, recorded_start, verify
    from replay.writing import copied_topics, write_replayed

    changes = _changes(args)
    snapshots = None
    if args.snapshots is not None:
        if not args.snapshots.is_dir():
            raise ReplayError(f"{args.snapshots}: no such folder (create it for the snapshots)")
        if args.snapshot_every is not None and not os.access(args.snapshots, os.W_OK):
            raise ReplayError(f"{args.snapshots}: the snapshot folder is not writable")
        snapshots = Snapshots(args.snapshots, args.snapshot_every or 0.0)
    with fetched(args.log) as path, LogReader(path) as reader:
        check_replayable(reader)
        nodes = Nodes(args.nodes)
        start_ns = _start_ns(args.start, reader.index.start_ns)
        if args.verify:
            check_verifiable(reader)
            if start_ns is None:
                start_ns = recorded_start(reader)
        result = replay_log(reader, changes, nodes=nodes, start_ns=start_ns, snapshots=snapshots)
        duration = reader.index.end_ns - reader.index.start_ns
        log_start = reader.index.start_ns
        if args.output is not None:
            write_replayed(args.output, reader, result, overwrite=args.force,
                           inputs=copied_topics(result, nodes),
                           source_name=None if is_local(args.log) else args.log)
        report = verify(reader, result, nodes) if args.verify else None
    what = "what-if replay" if not changes.empty else "replay"
    summary = (f"{args.log}: {what} of {fmt.duration(duration)}: {result.inputs} inputs, "
               f"{len(result.outputs)} outputs"
               + (f" (changed: {', '.join(f'{k}={v}' for k, v in changes.describe().items())}; "
                  "open loop)" if not changes.empty else ""))
    if result.start_ns is not None:
        before = (f"resumed from {result.resumed_from.name}" if result.resumed_from is not None
                  else "rebuilt from the start")
        summary += (f"; from {fmt.duration(result.start_ns - log_start)} on (state before it "
                    f"{before}, {result.fast_forwarded} inputs fed)")
    if result.snapshots_written:
        summary += f"; {len(result.snapshots_written)} snapshots in {args.snapshots}"
    if args.output is not None:
        summary += f"; written to {args.output}"
    tracking = replayed_tracking(result.outputs)
    if tracking is not None:
        summary += f"; {tracking.describe()}"
    lines = [summary]
    if isinstance(result.config, RealRunConfig):
        lines.append(_describe_real(result.config))
    if report is None:
        print("\n".join(lines))
        return 0
    if args.json:
        fmt.print_json(report.to_json())
    else:
        print("\n".join(lines))
        header = ["topic", "matched", "mismatched", "missing", "extra"]
        rows = [[t.topic, str(t.matched), str(t.mismatched), str(t.missing), str(t.extra)]
                for t in report.topics]
        if report.rounded:
            header.append("rounding only")
            for row, t in zip(rows, report.topics, strict=True):
                row.append(str(t.rounded))
        print("\n".join(fmt.table([header, *rows])))
        if report.not_compared:
            print(f"not in the log (recorded before they existed), not compared: "
                  f"{', '.join(report.not_compared)}")
        if report.identical:
            print("identical: every output matches the log byte for byte")
        elif report.first is None:
            where = ", ".join(f"{t.topic} ({t.rounded}, at most {t.largest_rounding:.1e})"
                              for t in report.rounded)
            print(f"identical up to floating-point rounding: every output matches the log byte "
                  f"for byte but messages on {where} differ in their last digits, as a CPU "
                  "with other vector instructions than the recording's computes them"
                  + (" (--exact: not accepted)" if args.exact else ""))
        else:
            d = report.first
            fields = f"; fields: {', '.join(d.fields)}" if d.fields else ""
            print(f"first divergence: {d.kind} on {d.topic} #{d.index} at "
                  f"{fmt.stamp(d.log_time_ns)}{fields}")
    return 0 if report.identical or (report.equivalent and not args.exact) else 1


def register_resim(commands: Commands) -> None:
    from objnav.strategy import Strategy

    parser = commands.add_parser(
        "resim", help="re-run a sim log's episode, closed loop, with a changed brain",
        description="Re-runs the episode of LOG in the simulator — the scene attached to the "
                    "log, the same start and seed — with the given changes, records it to OUT, "
                    "and reports the outcome next to the original.")
    parser.add_argument("log", type=Path, metavar="LOG")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                        help="the new episode's log")
    parser.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    parser.add_argument("--strategy", type=Strategy, choices=list(Strategy), default=None,
                        help="re-run with this strategy instead of the logged one")
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="change a setting of the episode configuration (repeatable)")
    parser.add_argument("--model", default=None, metavar="MODEL",
                        help="re-run with this semantic model instead of the logged one")
    parser.set_defaults(run=run_resim)


def run_resim(args: argparse.Namespace) -> int:
    from replay.resim import resimulate

    changes = _resim_changes(args)
    original, new = resimulate(args.log, args.output, changes, overwrite=args.force)
    rows = [["", "outcome", "time (s)", "path (m)", "SPL"]]
    for name, outcome in (("original", original), ("resimulated", new)):
        if outcome is None:
            rows.append([name, "(not recorded)", "", "", ""])
        else:
            rows.append([name, outcome.outcome, f"{outcome.time_s:.1f}",
                         f"{outcome.path_length_m:.2f}", f"{outcome.spl:.3f}"])
    changed = ", ".join(f"{k}={v}" for k, v in changes.describe().items()) or "no change"
    print(f"{args.output}: resimulated {args.log} ({changed})")
    print("\n".join(fmt.table(rows, indent="")))
    return 0
