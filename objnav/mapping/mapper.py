"""The mapping node: keyframe clouds registered by their poses, voxel-filtered, ray-cast into the
OctoMap, and projected to the 2-D passable grid (the paper's M = sum of P_k m_k)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from objnav.mapping.errors import MappingError
from objnav.mapping.grid import PassableGrid
from objnav.mapping.octree import OccupancyOctree
from objnav.mapping.voxel import voxel_down_sample
from objnav.messages.convert import Grid, Intrinsics
from objnav.slam.geometry import Matrix, depth_cloud, invert, rotation_angle, transform_points

# The rows of each strip of the grid redrawn after a keyframe, and the margin (cells) around its
# rays: a voxel the ray crosses reaches half a cell past it, the ray's end snapped to the centre
# of its voxel moves half a cell more.
STRIP_ROWS = 8
RAY_MARGIN_CELLS = 3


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
    # True: after a keyframe the grid is redrawn only in strips over the cells its rays crossed
    # (reading the octree costs per leaf: a third of the leaves of the rays' box), and the
    # octree's cubes that end just before a window paint nothing. False, as before: the whole
    # box of the rays is redrawn, and such a cube paints a block across the window.
    exact_redraw: bool = False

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
        self.octree = OccupancyOctree(self.config.resolution_m)
        self.grid = PassableGrid(self.config.resolution_m, self.config.size_m)
        self.keyframes = 0
        self._last_pose: Matrix | None = None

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
        self.octree.insert(cloud, (float(origin[0]), float(origin[1]), float(origin[2])),
                           config.max_range_m)
        self.keyframes += 1
        if len(cloud) == 0:
            return
        # Rays end at most max_range_m from the origin: the box of the ray ends bounds the change.
        direction = cloud - origin
        length = np.linalg.norm(direction, axis=1, keepdims=True)
        ends = origin + direction * np.minimum(1.0, config.max_range_m / np.maximum(length, 1e-9))
        half = config.resolution_m / 2
        margin = config.resolution_m
        low = np.minimum(ends.min(axis=0), origin) - margin
        high = np.maximum(ends.max(axis=0), origin) + margin
        box = self.grid.window((float(low[0]), float(low[1])), (float(high[0]), float(high[1])))
        # Exact: only the cells the rays crossed can change; the octree's leaves are read strip
        # by strip over them, not over the whole box of the rays.
        windows = self._ray_windows(origin, ends, box) if config.exact_redraw else [box]
        for window in windows:
            r0, r1, c0, c1 = window
            x0, y0 = self.grid.centre(r0, c0)
            x1, y1 = self.grid.centre(r1 - 1, c1 - 1)
            leaves = self.octree.leaves((x0 - half, y0 - half, config.band_min_m),
                                        (x1 + half, y1 + half, config.band_max_m))
            self.grid.redraw(window, leaves, exact=config.exact_redraw)

    def _ray_windows(self, origin: npt.NDArray[np.float64], ends: npt.NDArray[np.float64],
                     box: tuple[int, int, int, int]) -> list[tuple[int, int, int, int]]:
        """Windows of ``box`` (the box of the rays), strips of STRIP_ROWS rows, that cover
        every cell a ray from ``origin`` to one of ``ends`` may have updated: in each strip, the
        columns between the leftmost and the rightmost point of any ray inside it, widened by
        a margin that holds the octree's voxels along the ray and its end snapped to a voxel
        centre. Cells no ray crossed keep their projection: no voxel over them changed (a
        pruned cube splits into, or eight equal ones merge to, cubes of its value)."""
        res = self.config.resolution_m
        margin = RAY_MARGIN_CELLS * res
        ox, oy = float(origin[0]), float(origin[1])
        ex, ey = ends[:, 0], ends[:, 1]
        row_lo, row_hi, col_lo, col_hi = box
        windows = []
        for r0 in range(row_lo, row_hi, STRIP_ROWS):
            r1 = min(row_hi, r0 + STRIP_ROWS)
            # The strip's y range, widened by the margin: the rays' part in it (t along each ray).
            y_lo = self.grid.origin + r0 * res - margin
            y_hi = self.grid.origin + r1 * res + margin
            dy = ey - oy
            with np.errstate(divide="ignore", invalid="ignore"):
                t_a, t_b = (y_lo - oy) / dy, (y_hi - oy) / dy
            flat = dy == 0
            t_in = np.where(flat, 0.0, np.maximum(0.0, np.minimum(t_a, t_b)))
            t_out = np.where(flat, 1.0, np.minimum(1.0, np.maximum(t_a, t_b)))
            crosses = (t_in <= t_out) & (~flat | ((oy >= y_lo) & (oy <= y_hi)))
            if not crosses.any():
                continue
            dx = ex[crosses] - ox
            xs = np.concatenate([ox + t_in[crosses] * dx, ox + t_out[crosses] * dx])
            window = self.grid.window((float(xs.min()) - margin, y_lo + margin),
                                      (float(xs.max()) + margin, y_hi - margin))
            c0, c1 = max(col_lo, window[2]), min(col_hi, window[3])
            if c0 < c1:
                windows.append((r0, r1, c0, c1))
        return windows

    def grid_message(self, stamp_ns: int, frame_id: str = "map") -> Grid | None:
        """The passable grid: occupied cells grown by the robot's radius, free, unknown."""
        return self.grid.to_grid(stamp_ns, frame_id, inflate_m=self.config.robot_radius_m)
