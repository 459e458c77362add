"""`objnav eval episode LOG…`: the field's episode metrics from sim logs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from objnav.cli import format as fmt


def register(commands: Any) -> None:
    parser = commands.add_parser("eval", help="evaluate logs")
    kinds = parser.add_subparsers(dest="eval_command", metavar="WHAT", parser_class=type(parser))
    kinds.required = True
    episode = kinds.add_parser(
        "episode", help="success, time, path length, SPL, SoftSPL, distance to goal, cause",
        description="Computes the metrics from each log's ground-truth poses and scene: success "
                    "(centre within the success radius of a target footprint, target in view at "
                    "the end), time, path length, SPL (geodesic shortest path by fast marching "
                    "over the scene's free space), SoftSPL, distance to goal at the end, the "
                    "failure cause, and the numbers of decisions and saved frames.")
    episode.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    episode.add_argument("--json", action="store_true")
    episode.set_defaults(run=run_episode)


def run_episode(args: argparse.Namespace) -> int:
    from replay.evaluate import evaluate_episode

    metrics = [evaluate_episode(path) for path in args.logs]
    if args.json:
        print(json.dumps([m.to_json() for m in metrics], indent=2))
        return 0
    rows = [["log", "target", "success", "time s", "path m", "shortest m", "SPL", "SoftSPL",
             "DTG m", "cause", "decisions", "saved"]]
    for m in metrics:
        rows.append([str(m.log), m.target, "yes" if m.success else "no", f"{m.time_s:.1f}",
                     f"{m.path_length_m:.2f}", f"{m.shortest_path_m:.2f}", f"{m.spl:.3f}",
                     f"{m.soft_spl:.3f}", f"{m.distance_to_goal_m:.2f}", m.cause or "-",
                     str(m.decisions), str(m.saved_frames)])
    print("\n".join(fmt.table(rows, indent="")))
    if len(metrics) > 1:
        n = len(metrics)
        print(f"\nsuccess {sum(m.success for m in metrics) / n:.2f}, mean SPL "
              f"{sum(m.spl for m in metrics) / n:.3f}, mean SoftSPL "
              f"{sum(m.soft_spl for m in metrics) / n:.3f} over {n} episodes")
    return 0
