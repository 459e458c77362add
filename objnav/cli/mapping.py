"""`objnav map export LOG -o map.bt [--png grid.png]`: the OctoMap a log's run built."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from objnav.cli.args import Commands


def register(commands: Commands) -> None:
    parser = commands.add_parser("map", help="the map of a run: export its OctoMap and grid")
    kinds = parser.add_subparsers(dest="map_command", metavar="WHAT", parser_class=type(parser))
    kinds.required = True
    export = kinds.add_parser(
        "export", help="write the OctoMap (.bt) a log's run built, and a picture of its grid",
        description="Replays the log's SLAM and mapping nodes (exactly as live: the same keyframes, "
                    "the same octree) and writes the OctoMap in its binary format (.bt: octovis, "
                    "ROS octomap_server and octomap's tools read it); --png draws the passable grid "
                    "(white free, black occupied, grey unknown) with the SLAM trajectory.")
    export.add_argument("log", type=Path, metavar="LOG")
    export.add_argument("-o", "--output", type=Path, required=True, metavar="MAP.bt",
                        help="the OctoMap to write")
    export.add_argument("--png", type=Path, metavar="FILE", help="also draw the grid")
    export.add_argument("--force", action="store_true", help="overwrite the outputs")
    export.set_defaults(run=run_export)


def run_export(args: argparse.Namespace) -> int:
    from replay.map_export import export_map

    summary = export_map(args.log, args.output, png=args.png, overwrite=args.force)
    print(f"{args.output}: {summary.leaves} leaves at {summary.resolution_m:g} m from "
          f"{summary.keyframes} keyframes ({summary.memory_bytes / 1e6:.1f} MB in memory)"
          + (f"; grid drawn to {args.png}" if args.png else ""))
    return 0
