"""Which cells see a target: within a distance of its footprint with no wall between."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from objnav.world.geometry import Rect


def distance_to_rect(rect: Rect, gx: npt.NDArray[np.float64],
                     gy: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Each point's distance (m) from ``rect``'s footprint, 0 inside it."""
    lx, ly = gx - rect.cx, gy - rect.cy
    cos, sin = math.cos(rect.yaw), math.sin(rect.yaw)
    u, v = np.abs(cos * lx + sin * ly) - rect.sx / 2, np.abs(-sin * lx + cos * ly) - rect.sy / 2
    return np.asarray(np.hypot(np.maximum(u, 0), np.maximum(v, 0)))


def cell_centres(origin: tuple[float, float], shape: tuple[int, int],
                 resolution: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The x and y of every cell's centre, as two arrays of ``shape``."""
    ys = origin[1] + (np.arange(shape[0]) + 0.5) * resolution
    xs = origin[0] + (np.arange(shape[1]) + 0.5) * resolution
    gx, gy = np.meshgrid(xs, ys)
    return gx, gy


def unwalled(origin: tuple[float, float], resolution: float, walls: npt.NDArray[np.bool_],
             cells: npt.NDArray[np.bool_], rect: Rect) -> npt.NDArray[np.bool_]:
    """Which of ``cells`` have a line to ``rect``'s centre crossing no wall cell (those within a
    cell of the target left out: a target against a wall)."""
    gx, gy = cell_centres(origin, walls.shape, resolution)
    blocking = walls & (distance_to_rect(rect, gx, gy) > resolution)
    rows, cols = np.nonzero(cells)
    clear = np.zeros(cells.shape, dtype=bool)
    if not len(rows):
        return clear
    x0, y0 = gx[rows, cols], gy[rows, cols]
    count = max(2, math.ceil(float(np.hypot(rect.cx - x0, rect.cy - y0).max())
                             / (resolution / 2)) + 1)
    along = np.linspace(0.0, 1.0, count)[None, :]
    sr = np.floor((y0[:, None] + along * (rect.cy - y0)[:, None] - origin[1])
                  / resolution).astype(np.intp)
    sc = np.floor((x0[:, None] + along * (rect.cx - x0)[:, None] - origin[0])
                  / resolution).astype(np.intp)
    inside = (sr >= 0) & (sr < walls.shape[0]) & (sc >= 0) & (sc < walls.shape[1])
    hit = np.zeros(sr.shape, dtype=bool)
    hit[inside] = blocking[sr[inside], sc[inside]]
    clear[rows, cols] = ~hit.any(axis=1)
    return clear


def viewing_cells(origin: tuple[float, float], resolution: float, free: npt.NDArray[np.bool_],
                  walls: npt.NDArray[np.bool_] | None, rect: Rect,
                  radius: float) -> npt.NDArray[np.bool_]:
    """The ``free`` cells within ``radius`` of ``rect`` that see it past every wall (all of them
    within the radius without ``walls``): where an episode for it succeeds."""
    gx, gy = cell_centres(origin, free.shape, resolution)
    within = free & (distance_to_rect(rect, gx, gy) <= radius)
    if walls is not None:
        within &= unwalled(origin, resolution, walls, within, rect)
    return within
