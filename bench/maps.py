"""Map evaluation: a sim log's last /map against the ground truth rasterised from its scene.

The map is placed in the scene the way trajectory evaluation places the SLAM trajectory: by the
SE(3) alignment (Umeyama) of /slam/pose onto /ground_truth/pose (``Anchor.ALIGNED``), or by the
ground-truth pose at the first SLAM frame, where the map frame starts (``Anchor.FIRST_POSE``:
stricter, it also counts the drift of the whole map). Ground truth is the scene's free space
for the robot's footprint (objnav.world.reachability), the same notion as the map's passable
cells (obstacles grown by the robot's radius): a cell is free where the robot's centre may be.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from bench.episodes import sim_setup
from objnav.evaluation.align import AlignmentMethod, align
from objnav.evaluation.associate import associate
from objnav.evaluation.errors import EvaluationError
from objnav.mapping.grid import FREE, OCCUPIED
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.slam.geometry import matrix_from_pose
from objnav.world.reachability import free_space
from replay.errors import ReplayError
from replay.poses import read_poses
from replay.reader import LogReader


class Anchor(StrEnum):
    ALIGNED = "aligned"
    FIRST_POSE = "first"


@dataclass(frozen=True)
class MapMetrics:
    log: Path
    stamp_s: float  # of the map evaluated (the last one)
    cells: int  # known cells of the map
    occupied_iou: float  # occupied cells, over the cells the map knows
    free_precision: float  # of the map's free cells, the share truly free
    occupied_precision: float
    occupied_recall: float  # over the known cells
    coverage: float  # share of the scene's free space the map has observed
    anchor: Anchor = Anchor.ALIGNED

    def to_json(self) -> dict[str, Any]:
        values = asdict(self)
        values["log"] = str(self.log)
        values["anchor"] = self.anchor.value
        return values


def _ratio(numerator: int, denominator: int) -> float:
    return numerator / denominator if denominator else 0.0


def _world_from_map(path: Path, anchor: Anchor, start: c.StampedPose) -> npt.NDArray[np.float64]:
    if anchor is Anchor.FIRST_POSE:
        return matrix_from_pose(start.pose)
    gt = read_poses(path, Topic.GROUND_TRUTH_POSE.value)
    est = read_poses(path, Topic.SLAM_POSE.value)
    matches = associate(gt, est)
    alignment = align(est.positions[matches.est_index], gt.positions[matches.gt_index],
                      AlignmentMethod.SE3, source=str(path))
    transform = np.eye(4)
    transform[:3, :3] = alignment.rotation
    transform[:3, 3] = alignment.translation
    return transform


def evaluate_map(path: Path, anchor: Anchor = Anchor.ALIGNED) -> MapMetrics:
    with LogReader(path) as reader:
        config, scene = sim_setup(reader, path)
        grid = None
        for message in reader.messages([Topic.MAP]):
            grid = c.grid_from_msg(message.message)
        first_slam = next(iter(reader.messages([Topic.SLAM_POSE])), None)
        if grid is None or first_slam is None:
            raise ReplayError(f"{path}: no {Topic.MAP} and {Topic.SLAM_POSE} (recorded without mapping)")
        anchor_ns = c.pose_stamped_from_msg(first_slam.message).stamp_ns
        start = next((c.pose_stamped_from_msg(m.message) for m in reader.messages([Topic.GROUND_TRUTH_POSE])
                      if c.pose_stamped_from_msg(m.message).stamp_ns >= anchor_ns), None)
        if start is None:
            raise ReplayError(f"{path}: no {Topic.GROUND_TRUTH_POSE} at the first SLAM frame")
    # free_space keeps half a cell more than the radius; the map grows obstacles by the radius.
    truth = free_space(scene, config.robot.radius_m - grid.resolution / 2, grid.resolution)
    try:
        world_from_map = _world_from_map(path, anchor, start)
    except EvaluationError as err:
        raise ReplayError(f"{path}: {err}") from None
    rows, cols = grid.cells.shape
    x0, y0, _ = grid.origin.position
    gx, gy = np.meshgrid(x0 + (np.arange(cols) + 0.5) * grid.resolution,
                         y0 + (np.arange(rows) + 0.5) * grid.resolution)
    wx = world_from_map[0, 0] * gx + world_from_map[0, 1] * gy + world_from_map[0, 3]
    wy = world_from_map[1, 0] * gx + world_from_map[1, 1] * gy + world_from_map[1, 3]
    t_rows = np.floor((wy - truth.origin[1]) / truth.resolution).astype(np.intp)
    t_cols = np.floor((wx - truth.origin[0]) / truth.resolution).astype(np.intp)
    inside = ((t_rows >= 0) & (t_rows < truth.free.shape[0])
              & (t_cols >= 0) & (t_cols < truth.free.shape[1]))
    truly_free = np.zeros(grid.cells.shape, dtype=bool)
    truly_free[inside] = truth.free[t_rows[inside], t_cols[inside]]
    known = grid.cells != -1
    mapped_occupied = grid.cells == OCCUPIED
    mapped_free = grid.cells == FREE
    true_occupied = known & ~truly_free
    both = int(np.count_nonzero(mapped_occupied & true_occupied))
    # Free space observed: the scene's free cells the map covers, whichever way it called them.
    observed = np.zeros(truth.free.shape, dtype=bool)
    observed[t_rows[inside & known], t_cols[inside & known]] = True
    return MapMetrics(
        log=path, stamp_s=grid.stamp_ns / 1e9, cells=int(np.count_nonzero(known)),
        occupied_iou=_ratio(both, int(np.count_nonzero(mapped_occupied | true_occupied))),
        free_precision=_ratio(int(np.count_nonzero(mapped_free & truly_free)),
                              int(np.count_nonzero(mapped_free))),
        occupied_precision=_ratio(both, int(np.count_nonzero(mapped_occupied))),
        occupied_recall=_ratio(both, int(np.count_nonzero(true_occupied))),
        coverage=_ratio(int(np.count_nonzero(observed & truth.free)), int(np.count_nonzero(truth.free))),
        anchor=anchor)
