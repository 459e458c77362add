"""Where the robot's centre can be, on a grid: free cells, connected regions, reachability, and
the paths wide enough for the robot to leave its start by."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from objnav.world.geometry import Rect
from objnav.world.scene import Scene
from objnav.world.sightlines import viewing_cells

RESOLUTION_M = 0.05
# Room a path leaves on either side of the robot's footprint (m). More than half a cell: the
# footprint then stays clear all along a 4-connected path of cells whose centres are this much
# farther than the radius from every obstacle (clearance changes by at most the distance moved).
PATH_CLEARANCE_M = 0.05
# How far (m) a start may lie from those paths, along cells that keep the footprint clear: a
# start beside a wall or a piece of furniture turns away from it first.
LEAVE_M = 0.3


@dataclass(frozen=True)
class FreeSpace:
    """Cells whose centre keeps the robot's footprint clear of every obstacle."""

    origin: tuple[float, float]
    resolution: float
    free: npt.NDArray[np.bool_]  # [row = y, col = x]
    regions: npt.NDArray[np.int32]  # connected component label per free cell, 0 elsewhere
    robot_radius: float = 0.0
    obstacles: tuple[Rect, ...] = ()
    inside: npt.NDArray[np.bool_] | None = field(default=None, repr=False)  # cells in a room
    walls: npt.NDArray[np.bool_] | None = field(default=None, repr=False)  # cells under walls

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

    @cached_property
    def clearance(self) -> npt.NDArray[np.float64]:
        """Distance (m) from each cell's centre to the nearest obstacle, exact (not on the
        rasterised grid), capped a little past what the paths need."""
        cap = self.robot_radius + PATH_CLEARANCE_M + 2 * self.resolution
        return clearance_field(list(self.obstacles), self.origin, self.free.shape, self.resolution,
                               cap)

    def _inside(self) -> npt.NDArray[np.bool_]:
        return self.free if self.inside is None else self.inside

    def passable(self, clearance_m: float = PATH_CLEARANCE_M) -> FreeSpace:
        """The cells whose centre is at least the robot's radius plus ``clearance_m`` from every
        obstacle, in connected regions: where a path as wide as the robot plus that clearance on
        either side runs."""
        wide = self._inside() & (self.clearance >= self.robot_radius + clearance_m)
        regions, _ = ndimage.label(wide)
        return FreeSpace(self.origin, self.resolution, wide, regions.astype(np.int32),
                         self.robot_radius, self.obstacles, self.inside, self.walls)

    def viewing(self, rect: Rect, radius: float) -> npt.NDArray[np.bool_]:
        """Free cells within ``radius`` of ``rect`` that see it past every wall: where an
        episode for it ends (the shortest-path metric's goal)."""
        return viewing_cells(self.origin, self.resolution, self.free, self.walls, rect, radius)

    def leavable(self, targets: list[Rect], success_radius: float) -> npt.NDArray[np.bool_]:
        """Free cells a robot can leave for a target: a path as wide as the robot plus
        ``PATH_CLEARANCE_M`` on either side runs from within ``LEAVE_M`` of the cell to a cell
        within ``success_radius`` of a target that sees it past every wall (a target seen only
        through a wall cannot be reached), and the cell reaches it along cells whose centre
        keeps the footprint clear by half a cell (so that it stays clear between two
        centres)."""
        wide = self.passable()
        goal: set[int] = set()
        for rect in targets:
            goal |= set(np.unique(wide.regions[wide.viewing(rect, success_radius)]).tolist())
        goal.discard(0)
        reach = np.isin(wide.regions, sorted(goal)) & wide.free
        room = self._inside() & (self.clearance >= self.robot_radius + self.resolution / 2)
        for _ in range(round(LEAVE_M / self.resolution)):
            reach |= ndimage.binary_dilation(reach) & room
        return reach & self.free


def distance_to_rects(rects: list[Rect], xs: npt.NDArray[np.floating[Any]],
                      ys: npt.NDArray[np.floating[Any]]) -> npt.NDArray[np.float64]:
    """Per point (xs, ys), the distance to the nearest of ``rects``, by
    ``Rect.distance_to_point``'s arithmetic step for step (but for the last rounding of hypot,
    which two libraries may do differently)."""
    nearest = np.full(xs.shape, np.inf)
    for rect in rects:
        cos, sin = math.cos(rect.yaw), math.sin(rect.yaw)
        dx, dy = xs - rect.cx, ys - rect.cy
        ex = np.maximum(np.abs(cos * dx + sin * dy) - rect.sx / 2, 0.0)
        ey = np.maximum(np.abs(-sin * dx + cos * dy) - rect.sy / 2, 0.0)
        nearest = np.minimum(nearest, np.hypot(ex, ey))
    return nearest


def clearance_field(rects: list[Rect], origin: tuple[float, float], shape: tuple[int, int],
                    resolution: float, cap: float) -> npt.NDArray[np.float64]:
    """Per cell, the distance (m) from its centre to the nearest of ``rects``, at most ``cap``."""
    distance = np.full(shape, cap)
    ys = origin[1] + (np.arange(shape[0]) + 0.5) * resolution
    xs = origin[0] + (np.arange(shape[1]) + 0.5) * resolution
    for rect in rects:
        x0, y0, x1, y1 = rect.bounds()
        r0 = max(0, int((y0 - cap - origin[1]) / resolution))
        r1 = min(shape[0], int((y1 + cap - origin[1]) / resolution) + 2)
        c0 = max(0, int((x0 - cap - origin[0]) / resolution))
        c1 = min(shape[1], int((x1 + cap - origin[0]) / resolution) + 2)
        if r0 >= r1 or c0 >= c1:
            continue
        gx, gy = np.meshgrid(xs[c0:c1] - rect.cx, ys[r0:r1] - rect.cy)
        cos, sin = np.cos(rect.yaw), np.sin(rect.yaw)
        u = np.maximum(np.abs(cos * gx + sin * gy) - rect.sx / 2, 0.0)
        v = np.maximum(np.abs(-sin * gx + cos * gy) - rect.sy / 2, 0.0)
        np.minimum(distance[r0:r1, c0:c1], np.hypot(u, v), out=distance[r0:r1, c0:c1])
    return distance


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
    obstacles = scene.obstacles()
    occupied = rasterise(obstacles, origin, shape, resolution)
    inside = np.zeros(shape, dtype=bool)
    for room in scene.rooms:
        inside |= rasterise([room.rect], origin, shape, resolution)
    distance = ndimage.distance_transform_edt(~occupied) * resolution
    free = inside & (distance >= robot_radius_m + resolution / 2)
    regions, _ = ndimage.label(free)
    walls = rasterise([w.rect for w in scene.walls()], origin, shape, resolution)
    return FreeSpace(origin, resolution, free, regions.astype(np.int32), robot_radius_m,
                     tuple(obstacles), inside, walls)
