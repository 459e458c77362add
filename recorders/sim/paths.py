"""Episode metrics that need the ground truth: the geodesic shortest path and SPL."""

from __future__ import annotations

import math

import numpy as np

from objnav.world.geometry import Rect
from objnav.world.reachability import FreeSpace


def shortest_path_length(space: FreeSpace, x: float, y: float, targets: list[Rect],
                         success_radius: float) -> float:
    """Geodesic distance (m) from (x, y) to the nearest free point within ``success_radius`` of
    a target, by fast marching over the free space; inf when unreachable."""
    import skfmm

    rows, cols = space.free.shape
    ys = space.origin[1] + (np.arange(rows) + 0.5) * space.resolution
    xs = space.origin[0] + (np.arange(cols) + 0.5) * space.resolution
    gx, gy = np.meshgrid(xs, ys)
    goal = np.zeros(space.free.shape, dtype=bool)
    for rect in targets:
        lx, ly = gx - rect.cx, gy - rect.cy
        cos, sin = math.cos(rect.yaw), math.sin(rect.yaw)
        u, v = np.abs(cos * lx + sin * ly) - rect.sx / 2, np.abs(-sin * lx + cos * ly) - rect.sy / 2
        goal |= np.hypot(np.maximum(u, 0), np.maximum(v, 0)) <= success_radius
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


def spl(success: bool, shortest: float, travelled: float) -> float:
    """Success weighted by path length (Anderson et al., 2018)."""
    if not success or not math.isfinite(shortest):
        return 0.0
    return shortest / max(travelled, shortest, 1e-9)
