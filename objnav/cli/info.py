"""`objnav info LOG`: what a log holds, as `ros2 bag info` and `mcap info` show it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import add_json_argument

if TYPE_CHECKING:
    from objnav.cli.args import Commands
    from replay.reader import LogReader, LogSummary


def register(commands: Commands) -> None:
    parser = commands.add_parser("info", help="summarise a log",
                                 description="Duration, size, compression, topics with types, "
                                             "counts and rates, attachments and metadata.")
    parser.add_argument("log", type=Path, metavar="LOG")
    add_json_argument(parser, "the summary")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from replay.reader import LogReader

    with LogReader(args.log) as reader:
        summary = reader.summary()
        tracking = slam_tracking(reader)
    text = (fmt.json_text({**summary_json(summary), **tracking[0]}) if args.json
            else "\n".join(summary_lines(summary) + tracking[1]))
    try:
        print(text, flush=True)
    except BrokenPipeError:  # `objnav info LOG | head` is fine
        sys.stderr.close()
    return 0


def slam_tracking(reader: LogReader) -> tuple[dict[str, object], list[str]]:
    """How many frames the log's SLAM tracked and lost (its /slam/status), as JSON and lines;
    nothing for a log without /slam/status."""
    from replay.tracking import logged_tracking

    counts = logged_tracking(reader)
    if counts is None:
        return {}, []
    return ({"slam": {"frames": counts.frames, "lost": counts.lost,
                      "recovered": counts.recovered}},
            [f"{'SLAM:':<14}{counts.describe().removeprefix('SLAM: ')}"])


def summary_json(summary: LogSummary) -> dict[str, object]:
    return {
        "path": str(summary.path),
        "size_bytes": summary.size_bytes,
        "profile": summary.profile,
        "library": summary.library,
        "start_ns": summary.start_ns,
        "end_ns": summary.end_ns,
        "duration_s": summary.duration_ns / 1e9,
        "message_count": summary.message_count,
        "indexed": summary.indexed,
        "truncated": summary.truncated,
        "damaged_chunks": summary.damaged_chunks,
        "dropped_messages": summary.dropped_messages,
        "trailing_data": summary.trailing,
        "chunks": {
            "count": summary.chunks.count,
            "compressed_bytes": summary.chunks.compressed_bytes,
            "uncompressed_bytes": summary.chunks.uncompressed_bytes,
            "compression": summary.chunks.by_compression,
        },
        "topics": [
            {"topic": t.topic, "type": t.msgtype, "count": t.count,
             "frequency_hz": round(t.frequency_hz(summary.duration_ns), 6),
             "encoding": t.message_encoding, "schema_encoding": t.schema_encoding}
            for t in summary.topics
        ],
        "attachments": [{"name": n, "media_type": m, "size_bytes": s}
                        for n, m, s in summary.attachments],
        "metadata": summary.metadata,
    }


def summary_lines(summary: LogSummary) -> list[str]:
    chunks = summary.chunks
    compression = ", ".join(f"{name}: {count}" for name, count in chunks.by_compression.items())
    ratio = (f", ratio {chunks.uncompressed_bytes / chunks.compressed_bytes:.2f}"
             if chunks.compressed_bytes else "")
    state = "indexed" if summary.indexed else "scanned (no summary)"
    if summary.truncated:
        state += ", truncated"
    if summary.damaged_chunks:
        state += f", {summary.damaged_chunks} damaged chunks skipped"
    if summary.dropped_messages:
        state += f", {summary.dropped_messages} messages on lost channels dropped"
    if summary.trailing:
        state += f"; {summary.trailing}"
    lines = [
        f"File:         {summary.path}",
        f"Size:         {fmt.size(summary.size_bytes)} ({summary.size_bytes} bytes)",
        f"Profile:      {summary.profile or '(none)'}   library: {summary.library}",
        f"State:        {state}",
        f"Messages:     {summary.message_count}",
    ]
    if summary.message_count:
        lines += [
            f"Duration:     {fmt.duration(summary.duration_ns)}",
            f"Start:        {fmt.stamp(summary.start_ns)}",
            f"End:          {fmt.stamp(summary.end_ns)}",
        ]
    lines.append(f"Chunks:       {chunks.count} ({compression or 'none'}), "
                 f"{fmt.size(chunks.compressed_bytes)} stored of "
                 f"{fmt.size(chunks.uncompressed_bytes)}{ratio}")
    lines.append(f"Topics:       {len(summary.topics)}")
    rows = [[t.topic, t.msgtype or "(no schema)", f"{t.count} msgs",
             f"{t.frequency_hz(summary.duration_ns):.2f} Hz", t.message_encoding]
            for t in summary.topics]
    lines += fmt.table(rows)
    lines.append(f"Attachments:  {len(summary.attachments)}")
    lines += fmt.table([[name, media, fmt.size(size)] for name, media, size in summary.attachments])
    lines.append(f"Metadata:     {len(summary.metadata)}")
    for name, record in summary.metadata.items():
        lines.append(f"  {name}:")
        lines += fmt.table([[key, value] for key, value in record.items()], indent="    ")
    return lines
