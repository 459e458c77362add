"""`objnav replay LOG`: re-run the brain on a log's inputs; `--verify` proves the outputs equal."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from objnav.cli import format as fmt


def register(commands: Any) -> None:
    from objnav.policy import Strategy

    parser = commands.add_parser(
        "replay", help="re-run the brain on a log's inputs; --verify compares every output",
        description="Rebuilds the brain from the log alone (config and scene attachments, run "
                    "metadata), feeds it the logged inputs in log-time order on the log's clock "
                    "and collects its outputs. --verify compares them with the logged outputs, "
                    "byte for byte (exit 0 only when identical); -o writes them to a new log. "
                    "--strategy and --set make a what-if replay; it is open loop: the logged "
                    "images do not follow the new choices.")
    parser.add_argument("logs", nargs="+", type=Path, metavar="LOG",
                        help="one log, or many with --verify (a batch)")
    parser.add_argument("--verify", action="store_true")
    parser.add_argument("-o", "--output", type=Path, default=None, metavar="OUT")
    parser.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    parser.add_argument("--strategy", type=Strategy, choices=list(Strategy), default=None)
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="change a setting of the episode configuration, e.g. "
                             "oracle.min_pixels=80 (repeatable)")
    parser.add_argument("--model", default=None, metavar="MODEL",
                        help="replay with this semantic model instead of the logged one")
    parser.add_argument("--json", action="store_true", help="print the verification as JSON")
    parser.add_argument("--nodes", choices=["all", "policy"], default="all",
                        help="policy: re-run only the policy, on the logged detections")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="batch: verify logs on N processes")
    parser.add_argument("--table", type=Path, default=None, metavar="FILE",
                        help="batch: write the per-log results as Parquet")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from replay.errors import ReplayError

    if len(args.logs) == 1 and args.table is None:
        args.log = args.logs[0]
        return run_one(args)
    if not args.verify or args.output is not None or args.strategy or args.settings:
        raise ReplayError("several logs: only --verify (with --workers, --table) is supported; "
                          "replay with changes one log at a time")
    return run_batch(args)


def run_batch(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from replay.batch import verify_many, write_table

    with tqdm(total=len(args.logs), unit="log", leave=False, disable=None) as bar:
        rows = verify_many(args.logs, max(1, args.workers), progress=bar.update)
    if args.table is not None:
        write_table(rows, args.table, overwrite=args.force)
    if args.json:
        print(json.dumps([row.__dict__ for row in rows], indent=2))
    else:
        table = [["log", "status", "outputs", "mismatched", "missing", "extra", "first divergence"]]
        for row in rows:
            first = (f"{row.first_divergence_topic} at {row.first_divergence_ns}"
                     if row.first_divergence_ns is not None else row.error)
            table.append([row.log, row.status, str(row.outputs), str(row.mismatched),
                          str(row.missing), str(row.extra), first])
        print("\n".join(fmt.table(table, indent="")))
        identical = sum(row.status == "identical" for row in rows)
        print(f"{identical} of {len(rows)} logs replay identically")
    return 0 if all(row.status == "identical" for row in rows) else 1


def run_one(args: argparse.Namespace) -> int:
    from objnav.messages import topics_with_role
    from objnav.messages.topics import Role
    from replay.engine import (
        LOGGED_BY_POLICY_REPLAY,
        Changes,
        Nodes,
        parse_settings,
        replay_log,
        verify,
        write_replayed,
    )
    from replay.errors import ReplayError
    from replay.reader import LogReader

    changes = Changes(args.strategy, parse_settings(args.settings), args.model)
    if args.output is not None and args.output.exists() and not args.force:
        raise ReplayError(f"{args.output}: exists (use --force to overwrite)")
    with LogReader(args.log) as reader:
        nodes = Nodes(args.nodes)
        result = replay_log(reader, changes, nodes=nodes)
        duration = reader.index.end_ns - reader.index.start_ns
        if args.output is not None:
            copied = list(topics_with_role(Role.INPUT) + topics_with_role(Role.EVALUATION))
            if nodes is Nodes.POLICY:  # the perception, poses and map the policy ran on
                copied.extend(t for t in LOGGED_BY_POLICY_REPLAY if t not in copied)
            write_replayed(args.output, reader, result, overwrite=args.force, inputs=copied)
        report = verify(reader, result, nodes) if args.verify else None
    what = "what-if replay" if not changes.empty else "replay"
    summary = (f"{args.log}: {what} of {fmt.duration(duration)}: {result.inputs} inputs, "
               f"{len(result.outputs)} outputs"
               + (f" (changed: {', '.join(f'{k}={v}' for k, v in changes.describe().items())}; "
                  "open loop)" if not changes.empty else ""))
    if args.output is not None:
        summary += f"; written to {args.output}"
    if report is None:
        print(summary)
        return 0
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
    else:
        print(summary)
        rows = [[t.topic, str(t.matched), str(t.mismatched), str(t.missing), str(t.extra)]
                for t in report.topics]
        print("\n".join(fmt.table([["topic", "matched", "mismatched", "missing", "extra"], *rows])))
        if report.first is None:
            print("identical: every output matches the log byte for byte")
        else:
            d = report.first
            fields = f"; fields: {', '.join(d.fields)}" if d.fields else ""
            print(f"first divergence: {d.kind} on {d.topic} #{d.index} at "
                  f"{fmt.stamp(d.log_time_ns)}{fields}")
    return 0 if report.identical else 1


def register_resim(commands: Any) -> None:
    from objnav.policy import Strategy

    parser = commands.add_parser(
        "resim", help="re-run a sim log's episode, closed loop, with a changed brain",
        description="Re-runs the episode of LOG in the simulator — the scene attached to the "
                    "log, the same start and seed — with the given changes, records it to OUT, "
                    "and reports the outcome next to the original.")
    parser.add_argument("log", type=Path, metavar="LOG")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="OUT")
    parser.add_argument("--force", action="store_true")
    parser.add_argument("--strategy", type=Strategy, choices=list(Strategy), default=None)
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--model", default=None, metavar="MODEL")
    parser.set_defaults(run=run_resim)


def run_resim(args: argparse.Namespace) -> int:
    from replay.engine import Changes, parse_settings
    from replay.resim import resimulate

    changes = Changes(args.strategy, parse_settings(args.settings), args.model)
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
