"""`objnav record …`: make logs. For now, synthetic runs; the simulator comes next."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from objnav.cli.args import positive_float, positive_int, size_bytes


def register(commands: Any) -> None:
    from recorders.mcap.options import (
        DEFAULT_CHUNK_SIZE,
        DEFAULT_COMPRESSION,
        DEFAULT_FLUSH_INTERVAL_S,
        Compression,
    )

    parser = commands.add_parser("record", help="record a run to a log")
    sources = parser.add_subparsers(dest="source", metavar="SOURCE", parser_class=type(parser))
    sources.required = True
    synthetic = sources.add_parser(
        "synthetic", help="a synthetic run with every topic of the log contract",
        description="Records a made-up but consistent run: a robot on a circle, textured RGB-D "
                    "frames, odometry, ground truth, detections, decisions.")
    synthetic.add_argument("-o", "--output", type=Path, required=True, metavar="LOG")
    synthetic.add_argument("--duration", type=positive_float, default=5.0, metavar="S")
    synthetic.add_argument("--camera-rate", type=positive_float, default=10.0, metavar="HZ")
    synthetic.add_argument("--width", type=positive_int, default=320)
    synthetic.add_argument("--height", type=positive_int, default=240)
    synthetic.add_argument("--hfov", type=positive_float, default=math.pi / 3, metavar="RAD")
    synthetic.add_argument("--seed", type=int, default=0)
    synthetic.add_argument("--target", default="cup")
    synthetic.add_argument("--realtime", action="store_true",
                           help="pace on the wall clock and stamp with wall-clock time")
    synthetic.add_argument("--compression", type=Compression,
                           choices=list(Compression), default=DEFAULT_COMPRESSION)
    synthetic.add_argument("--chunk-size", type=size_bytes, default=DEFAULT_CHUNK_SIZE,
                           metavar="BYTES", help="e.g. 4M")
    synthetic.add_argument("--flush-interval", type=positive_float,
                           default=DEFAULT_FLUSH_INTERVAL_S, metavar="S",
                           help="close a chunk at least this often (bounds loss on a crash)")
    synthetic.add_argument("--force", action="store_true", help="overwrite LOG if it exists")
    synthetic.set_defaults(run=run_synthetic)

    from objnav.cli.sim import add_record_sim

    add_record_sim(sources)


def run_synthetic(args: argparse.Namespace) -> int:
    from recorders.mcap import LogWriter, WriterOptions
    from recorders.synthetic import SyntheticConfig, record_synthetic

    config = SyntheticConfig(duration_s=args.duration, camera_rate_hz=args.camera_rate,
                             width=args.width, height=args.height, hfov_rad=args.hfov,
                             seed=args.seed, target=args.target)
    options = WriterOptions(compression=args.compression, chunk_size=args.chunk_size,
                            flush_interval_s=args.flush_interval)
    with LogWriter(args.output, options, overwrite=args.force) as writer:
        count = record_synthetic(writer, config, realtime=args.realtime)
    print(f"{args.output}: recorded {count} messages")
    return 0
