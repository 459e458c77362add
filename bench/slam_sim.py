"""`objnav bench slam`: per-frame cost of visual odometry and mapping, and of one plan.

Frames come from a short recorded apartment episode at each resolution (rendered with depth
noise, so the costs are those of a realistic stream); each node runs alone on them in this
process, one thread, and is timed per frame. The plan crosses the apartment's ground-truth grid
at 5 cm, from the first room to the farthest reachable cell.
"""

from __future__ import annotations

import itertools
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from objnav.episode import EpisodeConfig, Localisation
from objnav.mapping import Mapper, MappingConfig
from objnav.mapping.grid import PassableGrid
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.paths import datasets_dir
from objnav.planning import FastMarchingPlanner, PlanStatus
from objnav.slam import RgbdOdometry, SlamConfig
from objnav.slam.geometry import matrix_from_pose
from objnav.world.camera import CameraConfig
from objnav.world.reachability import free_space
from objnav.world.scene import load_scene
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode
from replay.errors import ReplayError
from replay.reader import LogReader

ODOMETRY_AND_MAPPING_TARGET_MS = 40.0
PLAN_TARGET_MS = 15.0


@dataclass(frozen=True)
class SlamCost:
    width: int
    height: int
    frames: int
    keyframes: int
    odometry_ms: float  # mean per frame
    mapping_ms: float  # per frame, keyframe insertions spread over all frames
    mapping_per_keyframe_ms: float

    @property
    def total_ms(self) -> float:
        return self.odometry_ms + self.mapping_ms


def _frames(path: Path) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray]], c.Intrinsics]:
    images: dict[int, dict[str, np.ndarray]] = {}
    odometry: dict[int, np.ndarray] = {}
    intrinsics = None
    with LogReader(path) as reader:
        for m in reader.messages([Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE, Topic.CAMERA_INFO, Topic.ODOM]):
            if m.topic == Topic.CAMERA_INFO:
                intrinsics = c.camera_info_from_msg(m.message)
            elif m.topic == Topic.ODOM:
                odom = c.odometry_from_msg(m.message)
                odometry[odom.stamp_ns] = matrix_from_pose(odom.pose)
            else:
                images.setdefault(c.time_from_msg(m.message.header.stamp), {})[m.topic] = \
                    c.image_from_msg(m.message)
    assert intrinsics is not None
    frames = [(parts[Topic.COLOR_IMAGE], parts[Topic.DEPTH_IMAGE], odometry[stamp])
              for stamp, parts in sorted(images.items()) if len(parts) == 2 and stamp in odometry]
    return frames, intrinsics


def measure_slam(width: int, height: int, sim_seconds: float, folder: Path) -> SlamCost:
    path = folder / f"bench-slam-{width}x{height}.mcap"
    camera = CameraConfig(width=width, height=height, depth_noise=True)
    config = EpisodeConfig(seed=1, max_time_s=sim_seconds, camera=camera,
                           localisation=Localisation.ODOMETRY, mapping=False)
    with LogWriter(path, overwrite=True) as writer:
        run_episode(config, writer)
    frames, intrinsics = _frames(path)
    odometry = RgbdOdometry(SlamConfig(camera_height_m=camera.height_m, camera_pitch_rad=camera.pitch_rad))
    mapper = Mapper(MappingConfig())
    track_s = map_s = 0.0
    for k, (rgb, depth, odom) in enumerate(frames):
        start = time.perf_counter()
        result = odometry.track(k, rgb, depth, intrinsics, odom)
        middle = time.perf_counter()
        if result.keyframe is not None:
            mapper.integrate(depth, intrinsics, result.camera_pose)
        track_s += middle - start
        map_s += time.perf_counter() - middle
    n = max(1, len(frames))
    return SlamCost(width, height, len(frames), mapper.keyframes, 1000 * track_s / n,
                    1000 * map_s / n, 1000 * map_s / max(1, mapper.keyframes))


def measure_plan(repeats: int = 10) -> tuple[float, float]:
    """(ms per plan, path length m) across the apartment at 5 cm."""
    scene = load_scene(datasets_dir() / "scenes" / "apartment.toml")
    space = free_space(scene, 0.18, 0.05)
    grid = PassableGrid(0.05, 40.0)
    grid.inflated_m = 0.18  # the free space already keeps the robot's radius from obstacles
    rows, cols = np.nonzero(~space.free)
    x = np.asarray(space.origin[0] + (cols + 0.5) * space.resolution, dtype=np.float64)
    y = np.asarray(space.origin[1] + (rows + 0.5) * space.resolution, dtype=np.float64)
    r, q = grid.index(x, y)
    grid.occupied_cells[r, q] = True
    free = np.argwhere(space.regions == np.bincount(space.regions[space.regions > 0]).argmax())
    start = space.centre(*free[0])
    goal = space.centre(*free[-1])
    planner = FastMarchingPlanner(grid, margin_m=2.0)
    plan = planner.plan(start, goal, 0.3)
    if plan.status is PlanStatus.UNREACHABLE:
        raise ReplayError(f"bench slam: no path across the apartment from {start} to {goal}")
    began = time.perf_counter()
    for _ in range(repeats):
        plan = planner.plan(start, goal, 0.3)
    elapsed = (time.perf_counter() - began) / repeats
    length = sum(float(np.hypot(b[0] - a[0], b[1] - a[1])) for a, b in itertools.pairwise(plan.path))
    return 1000 * elapsed, length


def run_slam_bench(sim_seconds: float = 30.0, folder: Path | None = None) -> list[str]:
    lines = []
    with tempfile.TemporaryDirectory(prefix="objnav-bench-slam-") as scratch:
        where = folder or Path(scratch)
        costs = [measure_slam(w, h, sim_seconds, where) for w, h in ((320, 240), (640, 480))]
    lines.append("resolution  frames  keyframes  odometry ms/frame  mapping ms/frame  "
                 "mapping ms/keyframe  total ms/frame  replay x real time (5 Hz)")
    for cost in costs:
        lines.append(f"{cost.width}x{cost.height}     {cost.frames:<6}  {cost.keyframes:<9}  "
                     f"{cost.odometry_ms:<17.1f}  {cost.mapping_ms:<16.1f}  "
                     f"{cost.mapping_per_keyframe_ms:<19.1f}  {cost.total_ms:<14.1f}  "
                     f"{200.0 / cost.total_ms:.1f}")
    small = costs[0]
    lines.append(f"320x240 odometry + mapping: {small.total_ms:.1f} ms per frame, "
                 f"{small.total_ms / ODOMETRY_AND_MAPPING_TARGET_MS:.2f} of the "
                 f"{ODOMETRY_AND_MAPPING_TARGET_MS:g} ms target")
    plan_ms, length = measure_plan()
    lines.append(f"one plan across the apartment at 5 cm ({length:.1f} m): {plan_ms:.1f} ms, "
                 f"{plan_ms / PLAN_TARGET_MS:.2f} of the {PLAN_TARGET_MS:g} ms target")
    return lines
