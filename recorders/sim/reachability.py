"""Where the robot's centre can be, on a grid: free cells, connected regions, reachability."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from recorders.sim.geometry import Rect
from recorders.sim.scene import Scene

RESOLUTION_M = 0.05


@dataclass(frozen=True)
class FreeSpace:
    """Cells whose centre keeps the robot's footprint clear of every obstacle."""

    origin: tuple[float, float]
    resolution: float
    free: npt.NDArray[np.bool_]  # [row = y, col = x]
    regions: npt.NDArray[np.int32]  # connected component label per free cell, 0 elsewhere

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return (int((y - self.origin[1]) / self.resolution),
                int((x - self.origin[0]) / self.resolution))

    def centre(self, row: int, col: int) -> tuple[float, float]:
        return (self.origin[0] + (col + 0.5) * self.resolution,
                self.origin[1] + (row + 0.5) * self.resolution)

    def region_at(self, x: float, y: float) -> int:
        row, col = self.cell(x, y)
        if not (0 <= row < self.free.shape[0] and 0 <= col < self.free.shape[1]):
            return 0
        return int(self.regions[row, col])

    def regions_near(self, rect: Rect, distance: float) -> set[int]:
        """Regions with a free cell within ``distance`` of ``rect``."""
        x0, y0, x1, y1 = rect.bounds()
        r0, c0 = self.cell(x0 - distance, y0 - distance)
        r1, c1 = self.cell(x1 + distance, y1 + distance)
        found: set[int] = set()
        for row in range(max(0, r0), min(self.free.shape[0], r1 + 1)):
            for col in range(max(0, c0), min(self.free.shape[1], c1 + 1)):
                label = int(self.regions[row, col])
                if label and label not in found and rect.distance_to_point(
                        *self.centre(row, col)) <= distance:
                    found.add(label)
        return found


def rasterise(rects: list[Rect], origin: tuple[float, float], shape: tuple[int, int],
              resolution: float) -> npt.NDArray[np.bool_]:
    occupied = np.zeros(shape, dtype=bool)
    ys = origin[1] + (np.arange(shape[0]) + 0.5) * resolution
    xs = origin[0] + (np.arange(shape[1]) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    for rect in rects:
        x0, y0, x1, y1 = rect.bounds()
        r0 = max(0, int((y0 - origin[1]) / resolution) - 1)
        r1 = min(shape[0], int((y1 - origin[1]) / resolution) + 2)
        c0 = max(0, int((x0 - origin[0]) / resolution) - 1)
        c1 = min(shape[1], int((x1 - origin[0]) / resolution) + 2)
        if r0 >= r1 or c0 >= c1:
            continue
        lx, ly = gx[r0:r1, c0:c1] - rect.cx, gy[r0:r1, c0:c1] - rect.cy
        cos, sin = np.cos(rect.yaw), np.sin(rect.yaw)
        u, v = cos * lx + sin * ly, -sin * lx + cos * ly
        occupied[r0:r1, c0:c1] |= (np.abs(u) <= rect.sx / 2) & (np.abs(v) <= rect.sy / 2)
    return occupied


def free_space(scene: Scene, robot_radius_m: float, resolution: float = RESOLUTION_M) -> FreeSpace:
    x0, y0, x1, y1 = scene.bounds()
    origin = (x0 - 0.2, y0 - 0.2)
    shape = (int((y1 - y0 + 0.4) / resolution) + 1, int((x1 - x0 + 0.4) / resolution) + 1)
    occupied = rasterise(scene.obstacles(), origin, shape, resolution)
    inside = np.zeros(shape, dtype=bool)
    for room in scene.rooms:
        inside |= rasterise([room.rect], origin, shape, resolution)
    distance = ndimage.distance_transform_edt(~occupied) * resolution
    free = inside & (distance >= robot_radius_m + resolution / 2)
    regions, _ = ndimage.label(free)
    return FreeSpace(origin, resolution, free, regions.astype(np.int32))
