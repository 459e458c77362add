"""`objnav record …`: make logs. For now, synthetic runs; the simulator comes next."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from objnav.cli import format as fmt
from objnav.cli.args import (
    Commands,
    add_json_argument,
    duration,
    field_of_view,
    finite_float,
    image_side,
    rate,
    seed,
    size_bytes,
    target_class,
)


def register(commands: Commands) -> None:
    from recorders.logwriter.options import (
        DEFAULT_CHUNK_SIZE,
        DEFAULT_COMPRESSION,
        DEFAULT_FLUSH_INTERVAL_S,
        MAX_FLUSH_INTERVAL_S,
        Compression,
    )

    flush_interval = finite_float(0.0, MAX_FLUSH_INTERVAL_S, low_open=True,
                                  what="a time in seconds")

    parser = commands.add_parser("record", help="record a run to a log")
    sources = parser.add_subparsers(dest="source", metavar="SOURCE", parser_class=type(parser))
    sources.required = True
    synthetic = sources.add_parser(
        "synthetic", help="a synthetic run with every topic of the log contract",
        description="Records a made-up but consistent run: a robot on a circle, textured RGB-D "
                    "frames, odometry, ground truth, detections, decisions.")
    synthetic.add_argument("-o", "--output", type=Path, required=True, metavar="LOG",
                           help="the log to write")
    synthetic.add_argument("--duration", type=duration, default=5.0, metavar="S",
                           help="length of the run in log seconds")
    synthetic.add_argument("--camera-rate", type=rate, default=10.0, metavar="HZ",
                           help="RGB-D frames a second")
    synthetic.add_argument("--width", type=image_side, default=320, help="image width in pixels")
    synthetic.add_argument("--height", type=image_side, default=240,
                           help="image height in pixels")
    synthetic.add_argument("--hfov", type=field_of_view, default=math.pi / 3, metavar="RAD",
                           help="horizontal field of view in radians (default: pi/3)")
    synthetic.add_argument("--seed", type=seed, default=0, help="seed of the textures and noise")
    synthetic.add_argument("--target", type=target_class, default="cup",
                           help="COCO class of the made-up target")
    synthetic.add_argument("--realtime", action="store_true",
                           help="pace on the wall clock and stamp with wall-clock time")
    synthetic.add_argument("--compression", type=Compression,
                           choices=list(Compression), default=DEFAULT_COMPRESSION,
                           help="chunk compression")
    synthetic.add_argument("--chunk-size", type=size_bytes, default=DEFAULT_CHUNK_SIZE,
                           metavar="BYTES", help="e.g. 4M")
    synthetic.add_argument("--flush-interval", type=flush_interval,
                           default=DEFAULT_FLUSH_INTERVAL_S, metavar="S",
                           help="close a chunk at least this often, in log time (and, with "
                                "--realtime, wall time): bounds loss on a crash")
    synthetic.add_argument("--force", action="store_true", help="overwrite LOG if it exists")
    add_json_argument(synthetic, "the recording")
    synthetic.set_defaults(run=run_synthetic)

    from objnav.cli.sim import add_record_sim

    add_record_sim(sources)


def run_synthetic(args: argparse.Namespace) -> int:
    from recorders.logwriter import LogWriter, WriterOptions
    from recorders.synthetic import SyntheticConfig, record_synthetic

    config = SyntheticConfig(duration_s=args.duration, camera_rate_hz=args.camera_rate,
                             width=args.width, height=args.height, hfov_rad=args.hfov,
                             seed=args.seed, target=args.target)
    # Only a live recording flushes on the wall clock as well: a synthetic run off the clock is
    # deterministic, the same bytes however busy the machine.
    options = WriterOptions(compression=args.compression, chunk_size=args.chunk_size,
                            flush_interval_s=args.flush_interval, wall_clock_flush=args.realtime)
    with LogWriter(args.output, options, overwrite=args.force,
                   keep_on_error=args.realtime) as writer:
        if args.realtime:
            print(f"objnav: recording to {writer.temporary} (renamed to {args.output} when the "
                  "run ends; `objnav log recover` reads it if the recorder is killed)",
                  file=sys.stderr)
        count = record_synthetic(writer, config, realtime=args.realtime)
    if args.json:
        fmt.print_json({"log": args.output, "source": "synthetic", "messages": count,
                        "config": config})
    else:
        print(f"{args.output}: recorded {count} messages")
    return 0
