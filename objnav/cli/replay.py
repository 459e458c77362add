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
    parser.add_argument("log", type=Path, metavar="LOG")
    parser.add_argument("--verify", action="store_true")
    parser.add_argument("-o", "--output", type=Path, default=None, metavar="OUT")
    parser.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    parser.add_argument("--strategy", type=Strategy, choices=list(Strategy), default=None)
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                        help="change a setting of the episode configuration, e.g. "
                             "oracle.min_pixels=80 (repeatable)")
    parser.add_argument("--json", action="store_true", help="print the verification as JSON")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from objnav.messages import topics_with_role
    from objnav.messages.topics import Role
    from replay.engine import Changes, parse_settings, replay_log, verify, write_replayed
    from replay.errors import ReplayError
    from replay.reader import LogReader

    changes = Changes(args.strategy, parse_settings(args.settings))
    if args.output is not None and args.output.exists() and not args.force:
        raise ReplayError(f"{args.output}: exists (use --force to overwrite)")
    with LogReader(args.log) as reader:
        result = replay_log(reader, changes)
        duration = reader.index.end_ns - reader.index.start_ns
        if args.output is not None:
            write_replayed(args.output, reader, result, overwrite=args.force,
                           inputs=[t for t in topics_with_role(Role.INPUT)
                                   + topics_with_role(Role.EVALUATION)])
        report = verify(reader, result) if args.verify else None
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
