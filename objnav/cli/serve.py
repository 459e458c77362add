"""`objnav serve LOG`: a log played to Foxglove, live."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli.args import positive_float

if TYPE_CHECKING:
    from objnav.cli.args import Commands
    from recorders.logwriter import LogWriter


def add_live_arguments(parser: argparse.ArgumentParser, *, live_flag: bool) -> None:
    """--port (and, for record, --live) of the commands that serve to Foxglove."""
    from recorders.live import DEFAULT_PORT

    if live_flag:
        parser.add_argument("--live", action="store_true",
                            help="also serve the episode to Foxglove as it runs (WebSocket, "
                                 "objnav[live])")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help="the Foxglove WebSocket port on 127.0.0.1, 0 for any free one")


def register(commands: Commands) -> None:
    parser = commands.add_parser(
        "serve", help="play a log to Foxglove over a WebSocket (live view)",
        description="Serves LOG over the Foxglove WebSocket protocol (foxglove-sdk, the "
                    "optional extra objnav[live]) with the log's own topics, schemas and CDR "
                    "messages, paced on their log times. In Foxglove: Open connection, Foxglove "
                    "WebSocket, ws://127.0.0.1:PORT. Playback starts when a client subscribes.")
    parser.add_argument("log", type=Path, metavar="LOG")
    add_live_arguments(parser, live_flag=False)
    parser.add_argument("--speed", type=positive_float, default=1.0, metavar="FACTOR",
                        help="playback speed relative to the recording")
    parser.add_argument("--loop", action="store_true",
                        help="play again from the start at the end (until interrupted)")
    parser.set_defaults(run=run_serve)


def run_serve(args: argparse.Namespace) -> int:
    from recorders.live import LiveServer
    from replay.reader import LogReader
    from replay.serve import serve_log

    with LogReader(args.log) as reader, LiveServer(args.port) as server:
        def waiting() -> None:
            print(f"{args.log}: serving on {server.url}; waiting for Foxglove to connect",
                  file=sys.stderr)

        playback = serve_log(reader, server, speed=args.speed, loop=args.loop, on_waiting=waiting)
    print(f"{args.log}: served {playback.messages} messages on {playback.topics} topics")
    return 0


@contextlib.contextmanager
def log_writer(output: Path, force: bool, live_port: int | None,
               inputs: Sequence[Path] = ()) -> Iterator[LogWriter]:
    """The recorder's log writer; with ``live_port``, one that also serves to Foxglove (the
    server starts first, so that a port in use leaves no LOG behind)."""
    from recorders.logwriter import LogWriter

    if live_port is None:
        with LogWriter(output, overwrite=force, inputs=inputs) as writer:
            yield writer
        return
    from recorders.live import LiveLogWriter, LiveServer

    with LiveServer(live_port) as server:
        print(f"{output}: serving the episode on {server.url} (Foxglove WebSocket)",
              file=sys.stderr)
        with LiveLogWriter(output, server, overwrite=force, inputs=inputs) as writer:
            yield writer
