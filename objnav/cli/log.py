"""`objnav log doctor | recover | cat | view`: check, repair, print and draw logs."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import add_json_argument, positive_int, seconds, topic_name

if TYPE_CHECKING:
    from objnav.cli.args import Commands
    from replay.recover import RecoverReport

NS_PER_S = 1_000_000_000
# Window bounds at or above this are absolute UNIX times; below it, seconds from the log start.
ABSOLUTE_TIME_S = 1e9


def register(commands: Commands) -> None:
    parser = commands.add_parser("log", help="check, repair, print and draw logs",
                                 description="Tools for one log file.")
    tools = parser.add_subparsers(dest="log_command", metavar="TOOL",
                                  parser_class=type(parser))
    tools.required = True

    doctor = tools.add_parser("doctor", help="check magic, CRCs, indexes and that every "
                                             "message decodes (exit 0 only when all hold)")
    doctor.add_argument("log", type=Path, metavar="LOG")
    add_json_argument(doctor, "the checks")
    doctor.set_defaults(run=run_doctor)

    recover = tools.add_parser("recover", help="write a valid, indexed log with every message "
                                               "readable from a damaged or truncated one")
    recover.add_argument("log", type=Path, metavar="LOG")
    recover.add_argument("-o", "--output", type=Path, required=True, metavar="OUT",
                         help="the repaired log to write (never LOG itself)")
    recover.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    recover.set_defaults(run=run_recover)

    cat = tools.add_parser("cat", help="print messages as JSON lines",
                           description="One JSON object per message, in log-time order; arrays "
                                       "longer than --max-items are shown as shape and dtype. "
                                       "--start/--end are seconds from the log start, or UNIX "
                                       f"seconds when {ABSOLUTE_TIME_S:.0e} or more.")
    cat.add_argument("log", type=Path, metavar="LOG")
    cat.add_argument("--topics", nargs="+", type=topic_name, metavar="TOPIC",
                     help="only these topics (the leading / may be left out)")
    cat.add_argument("--start", type=seconds, metavar="S", help="from this time (inclusive)")
    cat.add_argument("--end", type=seconds, metavar="E", help="up to this time (exclusive)")
    cat.add_argument("--limit", type=positive_int, metavar="N", help="stop after N messages")
    cat.add_argument("--max-items", type=positive_int, default=16, metavar="N",
                     help="summarise arrays longer than N")
    cat.set_defaults(run=run_cat)

    view = tools.add_parser("view", help="a picture of the log at one moment, panel for panel "
                                         "as a Foxglove layout lays it out",
                            description="Draws the log at time T as the Foxglove layout's "
                                        "panels show it (the shipped "
                                        "datasets/foxglove/objnav.json unless --layout): the "
                                        "images with their annotations, the 3-D panel as a top "
                                        "view of the frame it follows, the latest messages and "
                                        "the plots. Topics the log lacks are left out with a "
                                        "note in their panel. The same inputs give the same "
                                        "PNG bytes.")
    view.add_argument("log", type=Path, metavar="LOG")
    view.add_argument("--at", type=seconds, metavar="T",
                      help="seconds from the log start (default: the middle of the log)")
    view.add_argument("-o", "--output", type=Path, required=True, metavar="PNG",
                      help="the picture to write")
    view.add_argument("--layout", type=Path, metavar="FILE",
                      help="a Foxglove layout (default: datasets/foxglove/objnav.json)")
    view.add_argument("--force", action="store_true", help="overwrite PNG if it exists")
    view.set_defaults(run=run_view)


def run_doctor(args: argparse.Namespace) -> int:
    from replay.doctor import diagnose

    report = diagnose(args.log)
    if args.json:
        fmt.print_json({
            "path": str(report.path), "healthy": report.healthy, "messages": report.messages,
            "chunks": report.chunks,
            "checks": [{"name": c.name, "status": c.status.value, "detail": c.detail}
                       for c in report.checks],
        })
    else:
        for check in report.checks:
            detail = f": {check.detail}" if check.detail else ""
            print(f"{check.status.value:<4} {check.name}{detail}")
        if report.healthy:
            print(f"{args.log}: healthy ({report.messages} messages in {report.chunks} chunks)")
        else:
            print(f"{args.log}: {len(report.problems)} problems")
    return 0 if report.healthy else 1


def run_recover(args: argparse.Namespace) -> int:
    from objnav.outputs import check_output
    from replay.recover import recover

    check_output(args.output, overwrite=args.force, inputs=[args.log])
    report = recover(args.log, args.output, overwrite=args.force)
    print(f"{args.output}: {recover_line(report)}")
    return 0


def recover_line(report: RecoverReport) -> str:
    """What recover saved and what it left, in one line."""
    parts = [f"saved {report.messages_saved} messages from {report.chunks_read} chunks"]
    if report.chunks_damaged:
        parts.append(f"{report.chunks_damaged} damaged chunks skipped")
    if report.bytes_skipped:
        parts.append(f"{report.bytes_skipped} bytes without a readable record skipped")
    if report.messages_dropped:
        channels = sorted({c for s in report.segments for c in s.dropped})
        parts.append(f"{report.messages_dropped} messages dropped (the channel records of "
                     f"channel {', '.join(map(str, channels))} are lost)")
    parts.append(f"{report.attachments_saved} attachments")
    if report.attachments_damaged:
        parts.append(f"{report.attachments_damaged} damaged attachments skipped")
    parts.append(f"{report.metadata_saved} metadata records")
    line = ", ".join(parts)
    if len(report.segments) > 1:
        logs = "; ".join(f"{s.messages_saved} from the log at byte {s.offset}"
                         for s in report.segments)
        line += f"; the file holds {len(report.segments)} concatenated logs ({logs})"
    if report.truncated_at is not None:
        line += (f"; {report.bytes_unread} bytes after byte {report.truncated_at} were "
                 "incomplete")
    for segment in report.segments:
        line += "".join(f"; {note}" for note in segment.notes)
    if report.trailing_junk:
        line += f"; {report.trailing_junk} bytes after the last footer are no log (not read)"
    return line


def _window_ns(value: float | None, log_start_ns: int) -> int | None:
    if value is None:
        return None
    if value >= ABSOLUTE_TIME_S:
        return round(value * NS_PER_S)
    return log_start_ns + round(value * NS_PER_S)


def run_cat(args: argparse.Namespace) -> int:
    from replay.jsonify import to_jsonable
    from replay.reader import LogReader

    with LogReader(args.log) as reader:
        start = _window_ns(args.start, reader.index.start_ns)
        end = _window_ns(args.end, reader.index.start_ns)
        if args.topics:
            known = {t.topic for t in reader.topics()}
            missing = [t for t in args.topics if t not in known]
            if missing:
                print(f"objnav: warning: {args.log}: no topic {', '.join(missing)} in the log",
                      file=sys.stderr)
        out = sys.stdout
        try:
            for count, message in enumerate(reader.messages(args.topics, start, end), 1):
                line = {
                    "topic": message.topic,
                    "type": message.msgtype,
                    "log_time_ns": message.log_time_ns,
                    "publish_time_ns": message.publish_time_ns,
                    "sequence": message.sequence,
                    "message": to_jsonable(message.message, args.max_items),
                }
                out.write(json.dumps(line, allow_nan=False) + "\n")
                if args.limit is not None and count >= args.limit:
                    break
            out.flush()
        except BrokenPipeError:  # `objnav log cat LOG | head` is fine
            sys.stderr.close()
    return 0


def run_view(args: argparse.Namespace) -> int:
    from replay.view import render_view

    view = render_view(args.log, args.output, at_s=args.at, layout=args.layout,
                       overwrite=args.force)
    print(f"{args.output}: {args.log} at {view.at_s:.3f} s of {view.duration_s:.3f} s, "
          f"{len(view.panels)} panels: {'; '.join(view.titles)}")
    for panel in view.panels:
        for note in panel.notes:
            print(f"  {panel.title}: {note}")
    return 0
