"""`objnav bench slam`: per-frame cost of odometry and mapping, and of one plan, vs the targets;
with --real DIR, tracking quality and cost on a real TUM RGB-D sequence next to OpenCV baselines."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from objnav.cli.args import duration

if TYPE_CHECKING:
    from objnav.cli.args import Commands


def register(suites: Commands) -> None:
    slam = suites.add_parser(
        "slam", help="per-frame cost of visual odometry and mapping, and of one plan",
        description="Records a short apartment episode at 320x240 and at 640x480 (depth noise on), "
                    "times the visual odometry and the mapping node on its frames (one process), "
                    "and one fast-marching plan across the apartment's grid at 5 cm; prints the "
                    "costs as ratios of the targets (40 ms per frame at 320x240, 15 ms per plan). "
                    "With --real DIR (a TUM RGB-D dataset folder: rgb.txt, depth.txt, "
                    "groundtruth.txt): the SLAM over its frames without wheel odometry, its ATE, "
                    "RPE per frame and per second and ms per frame, next to a plain OpenCV "
                    "frame-to-frame ORB + PnP RANSAC and OpenCV 5's cv2.Odometry RGB_DEPTH "
                    "measured in the same run, with the ratios.")
    slam.add_argument("--sim-seconds", type=duration, default=30.0, metavar="S",
                      help="sim seconds of each recorded episode")
    slam.add_argument("--dir", type=Path, default=None, metavar="DIR",
                      help="keep the recorded logs here")
    slam.add_argument("--real", type=Path, default=None, metavar="DIR",
                      help="a TUM RGB-D dataset folder to track instead of the sim episodes")
    slam.add_argument("--camera", default=None, metavar="NAME",
                      help="with --real: the camera's calibration, tum-fr1, tum-fr2 or tum-fr3 "
                           "(default: from the folder's name)")
    slam.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from replay.errors import ReplayError

    if args.real is not None:
        from bench.slam_real import real_bench_lines

        print("\n".join(real_bench_lines(args.real, args.camera)))
        return 0
    if args.camera is not None:
        raise ReplayError("--camera goes with --real DIR")
    from bench.slam_sim import run_slam_bench

    print("\n".join(run_slam_bench(args.sim_seconds, args.dir)))
    return 0
