"""Episode metrics that need the ground truth: the geodesic shortest path and SPL."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from objnav.world.geometry import Rect
from objnav.world.reachability import FreeSpace, rasterise
from objnav.world.scene import Scene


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
    ys = space.origin[1] + (np.arange(rows) + 0.5) * space.resolution
    xs = space.origin[0] + (np.arange(cols) + 0.5) * space.resolution
    gx, gy = np.meshgrid(xs, ys)
    goal = np.zeros(space.free.shape, dtype=bool)
    for rect in targets:
        within = space.free & (_distance_to(rect, gx, gy) <= success_radius)
        if walls is not None:
            within &= _unwalled(space, walls, gx, gy, within, rect)
        goal |= within
    goal &= space.free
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


def _distance_to(rect: Rect, gx: npt.NDArray[np.float64],
                 gy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Each point's distance (m) from ``rect``'s footprint, 0 inside it."""
    lx, ly = gx - rect.cx, gy - rect.cy
    cos, sin = math.cos(rect.yaw), math.sin(rect.yaw)
    u, v = np.abs(cos * lx + sin * ly) - rect.sx / 2, np.abs(-sin * lx + cos * ly) - rect.sy / 2
    return np.asarray(np.hypot(np.maximum(u, 0), np.maximum(v, 0)))


def wall_cells(scene: Scene, space: FreeSpace) -> npt.NDArray[np.bool_]:
    """The cells under the scene's walls, on the free space's grid (``shortest_path_length``'s
    ``walls``)."""
    return rasterise([w.rect for w in scene.walls()], space.origin, space.free.shape,
                     space.resolution)


def _unwalled(space: FreeSpace, walls: npt.NDArray[np.bool_], gx: npt.NDArray[np.float64],
              gy: npt.NDArray[np.float64], cells: npt.NDArray[np.bool_],
              rect: Rect) -> npt.NDArray[np.bool_]:
    """Which of ``cells`` have a line to ``rect``'s centre crossing no wall cell (those within a
    cell of the target left out: a target against a wall)."""
    res = space.resolution
    blocking = walls & (_distance_to(rect, gx, gy) > res)
    rows, cols = np.nonzero(cells)
    clear = np.zeros(cells.shape, dtype=bool)
    if not len(rows):
        return clear
    x0, y0 = gx[rows, cols], gy[rows, cols]
    count = max(2, math.ceil(float(np.hypot(rect.cx - x0, rect.cy - y0).max()) / (res / 2)) + 1)
    along = np.linspace(0.0, 1.0, count)[None, :]
    sr = np.floor((y0[:, None] + along * (rect.cy - y0)[:, None] - space.origin[1]) / res).astype(np.intp)
    sc = np.floor((x0[:, None] + along * (rect.cx - x0)[:, None] - space.origin[0]) / res).astype(np.intp)
    inside = (sr >= 0) & (sr < walls.shape[0]) & (sc >= 0) & (sc < walls.shape[1])
    hit = np.zeros(sr.shape, dtype=bool)
    hit[inside] = blocking[sr[inside], sc[inside]]
    clear[rows, cols] = ~hit.any(axis=1)
    return clear


def spl(success: bool, shortest: float, travelled: float) -> float:
    """Success weighted by path length (Anderson et al., 2018)."""
    if not success or not math.isfinite(shortest):
        return 0.0
    return shortest / max(travelled, shortest, 1e-9)
