"""`objnav diff A B`: decisions of two logs (a log and its replay, or two runs) compared."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import add_json_argument, count

if TYPE_CHECKING:
    from objnav.cli.args import Commands


def register(commands: Commands) -> None:
    parser = commands.add_parser(
        "diff", help="compare the decisions, poses and maps of two logs",
        description="Aligns the /decision messages of A and B by log time and lists where the "
                    "choice (mode, object, goal) differs: the first divergent decision, how many "
                    "changed, and a per-decision table. Poses: the ATE (SE(3) alignment) of B's "
                    "/slam/pose against A's, and of each against its /ground_truth/pose where "
                    "present. Maps: the occupied IoU of the last /map of each over the cells "
                    "both know. A replay is open loop, and the report says so.")
    parser.add_argument("a", type=Path, metavar="A")
    parser.add_argument("b", type=Path, metavar="B")
    add_json_argument(parser, "the differences")
    parser.add_argument("--limit", type=count, default=30, metavar="N", help="table rows (30)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from replay.diff import diff_decisions

    result = diff_decisions(args.a, args.b)
    if args.json:
        fmt.print_json(result.to_json())
    else:
        print(result.report(args.limit))
    return 0
