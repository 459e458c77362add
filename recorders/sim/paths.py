"""Episode metrics that need the ground truth: the geodesic shortest path and SPL."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from objnav.world.geometry import Rect
from objnav.world.reachability import FreeSpace, rasterise
from objnav.world.scene import Scene
from objnav.world.sightlines import viewing_cells


def shortest_path_length(space: FreeSpace, x: float, y: float, targets: list[Rect],
                         success_radius: float,
                         walls: npt.NDArray[np.bool_] | None = None) -> float:
    """Geodesic distance (m) from (x, y) to the nearest free point within ``success_radius`` of
    a target, by fast marching over the free space; inf when unreachable. With ``walls`` (the
    cells under walls, on the free space's grid) only points whose line to the target's centre
    crosses no wall count: success needs the target in view, and the radius reaches through
    walls into the next room (a keyboard's shortest path of 3.0 m ended in the kitchen behind
    it, where the one to a point that sees it is 6.7 m)."""
    import skfmm

    rows, cols = space.free.shape
    goal = np.zeros(space.free.shape, dtype=bool)
    for rect in targets:
        goal |= viewing_cells(space.origin, space.resolution, space.free, walls, rect,
                              success_radius)
    row, col = space.cell(x, y)
    if not goal.any() or not (0 <= row < rows and 0 <= col < cols) or not space.free[row, col]:
        return math.inf
    if goal[row, col]:
        return 0.0
    phi = np.ma.MaskedArray(np.where(goal, -1.0, 1.0), mask=~space.free)
    distance = skfmm.distance(phi, dx=space.resolution)
    value = distance[row, col]
    if np.ma.is_masked(value) or not np.isfinite(value):
        return math.inf
    return float(value)


def wall_cells(scene: Scene, space: FreeSpace) -> npt.NDArray[np.bool_]:
    """The cells under the scene's walls, on the free space's grid (``shortest_path_length``'s
    ``walls``)."""
    if space.walls is not None:
        return space.walls
    return rasterise([w.rect for w in scene.walls()], space.origin, space.free.shape,
                     space.resolution)


def spl(success: bool, shortest: float, travelled: float) -> float:
    """Success weighted by path length (Anderson et al., 2018)."""
    if not success or not math.isfinite(shortest):
        return 0.0
    return shortest / max(travelled, shortest, 1e-9)
