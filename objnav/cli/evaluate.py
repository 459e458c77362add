"""`objnav eval episode LOG…`: the field's episode metrics from sim logs.
`objnav eval trajectory`: ATE and RPE of an estimate against ground truth, as the TUM benchmark
tools and evo compute them, from TUM files or log topics."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli import format as fmt
from objnav.cli.args import MAX_TIME_S, add_json_argument, count, finite_float, topic_name
from objnav.cli.helpformat import RawDescriptionDefaultsHelpFormatter

if TYPE_CHECKING:
    from objnav.cli.args import Commands
    from objnav.evaluation.metrics import Statistics, TrajectoryEvaluation
    from objnav.evaluation.trajectory import Trajectory


def register(commands: Commands) -> None:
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
    add_json_argument(episode, "the metrics")
    episode.set_defaults(run=run_episode)
    _register_trajectory(kinds)
    grid = kinds.add_parser(
        "map", help="the map's grid against the scene: occupied IoU, free precision, coverage",
        description="Compares each sim log's last /map with the ground truth rasterised from its "
                    "scene (free where the robot's centre may be, the map's own notion of "
                    "passable), placed by the SE(3) alignment of the SLAM trajectory onto the ground "
                    "truth (or --anchor first: the true pose at the first SLAM frame). Over the "
                    "cells the map knows: IoU, precision and recall of occupied cells, precision of "
                    "free cells; coverage is the share of the scene's free space the map observed.")
    grid.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    grid.add_argument("--anchor", choices=["aligned", "first"], default="aligned",
                      help="place the map by the SE(3) alignment of /slam/pose onto the ground "
                           "truth (aligned, as trajectory evaluation does), or by the true pose "
                           "at the first SLAM frame (also counts the whole map's drift)")
    add_json_argument(grid, "the metrics")
    grid.set_defaults(run=run_map)


def run_map(args: argparse.Namespace) -> int:
    from bench.maps import Anchor, evaluate_map

    metrics = [evaluate_map(path, Anchor(args.anchor)) for path in args.logs]
    if args.json:
        fmt.print_json([m.to_json() for m in metrics])
        return 0
    rows = [["log", "cells", "occupied IoU", "occ. precision", "occ. recall", "free precision",
             "coverage"]]
    for m in metrics:
        rows.append([str(m.log), str(m.cells), f"{m.occupied_iou:.3f}", f"{m.occupied_precision:.3f}",
                     f"{m.occupied_recall:.3f}", f"{m.free_precision:.3f}", f"{m.coverage:.3f}"])
    print("\n".join(fmt.table(rows, indent="")))
    return 0


def run_episode(args: argparse.Namespace) -> int:
    from bench.episodes import evaluate_episode

    metrics = [evaluate_episode(path) for path in args.logs]
    if args.json:
        fmt.print_json([m.to_json() for m in metrics])
        return 0
    rows = [["log", "target", "success", "time s", "path m", "shortest m", "SPL", "SoftSPL",
             "DTG m", "seen to success s", "cause", "decisions", "saved"]]
    for m in metrics:
        rows.append([str(m.log), m.target, "yes" if m.success else "no", f"{m.time_s:.1f}",
                     f"{m.path_length_m:.2f}", f"{m.shortest_path_m:.2f}", f"{m.spl:.3f}",
                     f"{m.soft_spl:.3f}", f"{m.distance_to_goal_m:.2f}",
                     f"{m.sighting_to_success_s:.1f}" if math.isfinite(m.sighting_to_success_s)
                     else "-", m.cause or "-",
                     str(m.decisions), str(m.saved_frames)])
    print("\n".join(fmt.table(rows, indent="")))
    if len(metrics) > 1:
        n = len(metrics)
        print(f"\nsuccess {sum(m.success for m in metrics) / n:.2f}, mean SPL "
              f"{sum(m.spl for m in metrics) / n:.3f}, mean SoftSPL "
              f"{sum(m.soft_spl for m in metrics) / n:.3f} over {n} episodes")
    return 0


# --- trajectory -------------------------------------------------------------------------------

TRAJECTORY_DESCRIPTION = """\
Absolute trajectory error (ATE) and relative pose error (RPE) of an estimated trajectory
against ground truth, equal to the TUM RGB-D benchmark tools (evaluate_ate.py, evaluate_rpe.py)
and evo (evo_ape, evo_rpe). Each trajectory is a TUM file (timestamp tx ty tz qx qy qz qw) or a
topic of --log: PoseStamped, PoseWithCovarianceStamped, Odometry, Path (its last message) or
TFMessage named as /tf:PARENT:CHILD or '/tf:PARENT->CHILD' (quoted: '>' redirects in a shell;
transforms are composed through the TF tree, /tf_static included) or /tf:CHILD (its own
transform); pose stamps are the messages' header stamps.

Stamps are paired with --association tum (associate.py: greedy, one-to-one, |dt| < max diff)
or evo (nearest stamp of the longer trajectory, |dt| <= max diff); --offset is added to the
estimate's stamps. The estimate is aligned by Umeyama (se3, sim3 or none). RPE per frame and
per second is computed as evaluate_rpe.py --fixed_delta does (--rpe tum, over the whole
estimate, ground truth within twice its median interval) or per frame as evo_rpe does (--rpe
evo, consecutive associated pairs); per second is always evaluate_rpe.py's (evo has no time
delta). Rotational errors are in degrees."""


def _register_trajectory(kinds: Commands) -> None:
    # Plain strings and numbers here (the enums and defaults live in objnav.evaluation, which
    # is imported when the command runs, not when `objnav --help` builds the parser).
    parser = kinds.add_parser("trajectory", help="ATE and RPE against ground truth (TUM tools, evo)",
                              description=TRAJECTORY_DESCRIPTION,
                              formatter_class=RawDescriptionDefaultsHelpFormatter)
    gt = parser.add_mutually_exclusive_group(required=True)
    gt.add_argument("--gt", type=Path, metavar="FILE", help="ground truth, TUM format")
    gt.add_argument("--gt-topic", type=topic_name, metavar="TOPIC",
                    help="ground truth from a topic of --log (the leading / may be left out)")
    est = parser.add_mutually_exclusive_group(required=True)
    est.add_argument("--est", type=Path, metavar="FILE", help="estimate, TUM format")
    est.add_argument("--est-topic", type=topic_name, metavar="TOPIC",
                     help="estimate from a topic of --log (the leading / may be left out)")
    parser.add_argument("--log", type=Path, metavar="LOG", help="the log the topics come from")
    parser.add_argument("--max-diff", type=finite_float(0.0, 3600.0), default=0.02,
                        metavar="SECONDS",
                        help="largest stamp difference of a pair (0.02 as evaluate_ate.py; evo's "
                             "own is 0.01)")
    parser.add_argument("--offset", type=finite_float(-MAX_TIME_S, MAX_TIME_S), default=0.0,
                        metavar="SECONDS",
                        help="added to the estimate's stamps")
    parser.add_argument("--align", choices=("se3", "sim3", "none"), default="se3",
                        help="Umeyama alignment")
    parser.add_argument("--association", choices=("tum", "evo"), default="tum",
                        help="stamp pairing")
    parser.add_argument("--rpe", choices=("tum", "evo"), default=None,
                        help="RPE per frame as evaluate_rpe.py or evo_rpe (default: as "
                             "--association)")
    parser.add_argument("--rpe-max-pairs", type=count, default=10_000, metavar="N",
                        help="evaluate_rpe.py's --max_pairs: more pairs are sampled (seed 0); "
                             "0 for all")
    add_json_argument(parser, "the results")
    parser.add_argument("--png", type=Path, metavar="FILE",
                        help="plot: trajectories from above after alignment, error over time")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --png")
    parser.set_defaults(run=run_trajectory)


def _load(file: Path | None, topic: str | None, log: Path | None, flag: str) -> Trajectory:
    from objnav.evaluation.errors import EvaluationError
    from objnav.evaluation.trajectory import read_tum

    if file is not None:
        return read_tum(file)
    if log is None:
        raise EvaluationError(f"--{flag}-topic {topic} needs --log LOG")
    from replay.poses import read_poses

    assert topic is not None
    return read_poses(log, topic)


def run_trajectory(args: argparse.Namespace) -> int:
    from objnav.evaluation.align import AlignmentMethod
    from objnav.evaluation.associate import AssociationMethod
    from objnav.evaluation.errors import EvaluationError
    from objnav.evaluation.metrics import RpeDefinition, evaluate_trajectories

    if args.log is not None and args.gt_topic is None and args.est_topic is None:
        raise EvaluationError(f"{args.log}: --log is given but neither --gt-topic nor --est-topic")
    inputs = [args.gt, args.est, args.log]
    if args.png is not None:
        from objnav.outputs import check_output

        check_output(args.png, overwrite=args.force, inputs=inputs)
    gt = _load(args.gt, args.gt_topic, args.log, "gt")
    est = _load(args.est, args.est_topic, args.log, "est")
    evaluation = evaluate_trajectories(gt, est, max_diff_s=args.max_diff, offset_s=args.offset,
                                       association=AssociationMethod(args.association),
                                       alignment=AlignmentMethod(args.align),
                                       rpe=RpeDefinition(args.rpe) if args.rpe else None,
                                       rpe_max_pairs=args.rpe_max_pairs)
    if args.png is not None:
        from objnav.evaluation.plot import render_png
        from objnav.outputs import write_bytes

        write_bytes(args.png, render_png(evaluation), overwrite=args.force, inputs=inputs)
    if args.json:
        fmt.print_json(evaluation.to_json())
        return 0
    print("\n".join(_trajectory_report(evaluation)))
    return 0


def _trajectory_report(evaluation: TrajectoryEvaluation) -> list[str]:
    ate = evaluation.ate
    matches, alignment = ate.matches, ate.alignment
    lines = [f"ground truth  {evaluation.gt.source}: {len(evaluation.gt)} poses over "
             f"{evaluation.gt.duration_s:.3f} s",
             f"estimate      {evaluation.est.source}: {len(evaluation.est)} poses over "
             f"{evaluation.est.duration_s:.3f} s",
             f"association   {matches.method.value}, max diff {matches.max_diff_s:g} s, offset "
             f"{matches.offset_s:g} s: {len(matches)} pairs",
             f"alignment     {alignment.method.value}, scale {alignment.scale:.6f}", ""]
    rows = [["", "definition", "pairs", "rmse", "mean", "median", "std", "min", "max"]]

    def row(name: str, definition: str, stats: Statistics) -> None:
        rows.append([name, definition, str(stats.count),
                     *(f"{v:.6f}" for v in (stats.rmse, stats.mean, stats.median, stats.std,
                                             stats.min, stats.max))])

    row("ATE [m]", matches.method.value, ate.translation_m)
    for label, rpe in (("per frame", evaluation.rpe_per_frame),
                       ("per second", evaluation.rpe_per_second)):
        if rpe is not None:
            row(f"RPE {label} [m]", rpe.definition.value, rpe.translation_m)
            row(f"RPE {label} [deg]", rpe.definition.value, rpe.rotation_deg)
    lines.extend(fmt.table(rows, indent=""))
    lines.extend(f"note: {note}" for note in evaluation.notes)
    return lines
