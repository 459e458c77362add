"""The mapping node: keyframe clouds registered by their poses, voxel-filtered, ray-cast into the
OctoMap, and projected to the 2-D passable grid (the paper's M = sum of P_k m_k)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from objnav.mapping.band import BandVolume
from objnav.mapping.errors import MappingError
from objnav.mapping.grid import PassableGrid
from objnav.mapping.octree import OccupancyOctree
from objnav.mapping.voxel import voxel_down_sample
from objnav.messages.convert import Grid, Intrinsics
from objnav.slam.geometry import Matrix, depth_cloud, invert, rotation_angle, transform_points


@dataclass(frozen=True)
class MappingConfig:
    resolution_m: float = 0.05  # octree voxels and grid cells
    # Sensor range used for the map (further readings only clear space): the depth noise grows
    # with the square of the distance, and beyond 3.5 m it smears walls over several cells.
    max_range_m: float = 3.5
    pixel_stride: int = 2  # at 320x240; scaled with the width
    # The robot's height band: voxels between these heights block it.
    band_min_m: float = 0.1
    band_max_m: float = 1.0
    robot_radius_m: float = 0.18
    size_m: float = 40.0  # the grid's extent around the map origin
    # Whether keyframes of lost frames go into the map: their pose is the prediction alone (the
    # wheel odometry's, or a hand-held camera's motion model), no visual fix.
    lost_keyframes: bool = False
    # The SLAM's keyframes mapped: one each time the camera has moved or turned this much since
    # the last one mapped (0 and 0: every one). A frame-to-frame SLAM makes every frame one.
    keyframe_distance_m: float = 0.0
    keyframe_angle_rad: float = 0.0
    # True: an octree cube that ends just before the grid's redraw window (the octree's box
    # query returns those, one key short of the box) paints nothing. False, as the grid was
    # drawn before: such a cube paints a block across the window, free or occupied.
    exact_redraw: bool = False
    # True: the grid is drawn from the band's own log-odds volume, ray-cast in numpy
    # (objnav.mapping.band), and the octree is filled only when asked for; False, as before:
    # the grid redrawn from the octree's leaves over each keyframe's window.
    band_volume: bool = False

    def __post_init__(self) -> None:
        if not 0.01 <= self.resolution_m <= 0.5:
            raise MappingError(f"mapping.resolution_m {self.resolution_m} is outside 0.01 .. 0.5")
        if self.max_range_m <= 0.5:
            raise MappingError(f"mapping.max_range_m must exceed 0.5 m, got {self.max_range_m}")
        if not 0 <= self.band_min_m < self.band_max_m:
            raise MappingError(f"mapping height band {self.band_min_m}..{self.band_max_m} m is empty")
        if self.keyframe_distance_m < 0 or self.keyframe_angle_rad < 0:
            raise MappingError("mapping keyframe distance and angle must be >= 0, got "
                               f"{self.keyframe_distance_m} m, {self.keyframe_angle_rad} rad")
        if self.pixel_stride < 1:
            raise MappingError(f"mapping.pixel_stride must be at least 1, got {self.pixel_stride}")


class Mapper:
    def __init__(self, config: MappingConfig | None = None) -> None:
        self.config = config or MappingConfig()
        self._octree = OccupancyOctree(self.config.resolution_m)
        self.grid = PassableGrid(self.config.resolution_m, self.config.size_m)
        self.band = (BandVolume(self.grid, self.config.band_min_m, self.config.band_max_m)
                     if self.config.band_volume else None)
        self.keyframes = 0
        self._last_pose: Matrix | None = None
        # Clouds (and origins) not yet in the octree: with the band volume nothing reads it
        # while mapping, so its ray casting waits until someone does.
        self._pending: list[tuple[npt.NDArray[np.float64], tuple[float, float, float]]] = []

    @property
    def octree(self) -> OccupancyOctree:
        """The 3-D map, every keyframe integrated so far in it."""
        for cloud, origin in self._pending:
            self._octree.insert(cloud, origin, self.config.max_range_m)
        self._pending.clear()
        return self._octree

    def wants(self, camera_pose: Matrix) -> bool:
        """Whether a keyframe at ``camera_pose`` is far enough from the last one mapped."""
        config, last = self.config, self._last_pose
        if last is None or (config.keyframe_distance_m == 0 and config.keyframe_angle_rad == 0):
            return True
        moved = invert(last) @ camera_pose
        return (float(np.linalg.norm(moved[:3, 3])) >= config.keyframe_distance_m
                or rotation_angle(moved) >= config.keyframe_angle_rad)

    def integrate(self, depth_mm: npt.NDArray[np.uint16], intrinsics: Intrinsics,
                  camera_pose: Matrix) -> None:
        """One keyframe: its cloud into the octree, and the grid redrawn where the rays went."""
        config = self.config
        self._last_pose = camera_pose
        stride = max(1, round(config.pixel_stride * intrinsics.width / 320))
        # Readings beyond the range still clear space along their first max_range_m metres.
        optical = depth_cloud(depth_mm, intrinsics, stride, 0.05, math.inf)
        cloud = voxel_down_sample(transform_points(camera_pose, optical), config.resolution_m)
        origin = camera_pose[:3, 3]
        sensor = (float(origin[0]), float(origin[1]), float(origin[2]))
        if self.band is None:
            self._octree.insert(cloud, sensor, config.max_range_m)
        else:
            self._pending.append((cloud, sensor))
        self.keyframes += 1
        if len(cloud) == 0:
            return
        # Rays end at most max_range_m from the origin: the box of the ray ends bounds the change.
        direction = cloud - origin
        length = np.linalg.norm(direction, axis=1, keepdims=True)
        ends = origin + direction * np.minimum(1.0, config.max_range_m / np.maximum(length, 1e-9))
        margin = config.resolution_m
        low = np.minimum(ends.min(axis=0), origin) - margin
        high = np.maximum(ends.max(axis=0), origin) + margin
        window = self.grid.window((float(low[0]), float(low[1])), (float(high[0]), float(high[1])))
        if self.band is not None:
            self.band.insert(cloud, origin, config.max_range_m, window)
            self.grid.set_window(window, *self.band.project(window))
            return
        r0, r1, c0, c1 = window
        x0, y0 = self.grid.centre(r0, c0)
        x1, y1 = self.grid.centre(r1 - 1, c1 - 1)
        half = config.resolution_m / 2
        leaves = self._octree.leaves((x0 - half, y0 - half, config.band_min_m),
                                    (x1 + half, y1 + half, config.band_max_m))
        self.grid.redraw(window, leaves, exact=config.exact_redraw)

    def grid_message(self, stamp_ns: int, frame_id: str = "map") -> Grid | None:
        """The passable grid: occupied cells grown by the robot's radius, free, unknown."""
        return self.grid.to_grid(stamp_ns, frame_id, inflate_m=self.config.robot_radius_m)
