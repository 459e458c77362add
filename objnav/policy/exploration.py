"""Frontiers of the map and how far the robot has to travel to them.

A frontier cell is an observed free cell with an unknown cell beside it (four-neighbourhood);
frontier cells that touch (eight-neighbourhood) form one frontier. Travel distances are geodesic:
fast marching from the robot over every cell that is not occupied (the map's occupied cells are
already grown by the robot's radius)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from objnav.planning.grid import SquareGrid

Window = tuple[int, int, int, int]  # r0, r1, c0, c1
EIGHT = np.ones((3, 3), dtype=bool)


class FrontierGrid(Protocol):
    """What frontier extraction reads: the map's square of cells (see objnav.mapping.MapGrid)."""

    resolution: float
    cells: int
    origin: float
    occupied_cells: npt.NDArray[np.bool_]
    free_cells: npt.NDArray[np.bool_]


@dataclass(frozen=True)
class Frontier:
    cells: int
    centroid: tuple[float, float]
    # The frontier's cell nearest its centroid: where the robot goes to look past it.
    goal: tuple[float, float]
    goal_cell: tuple[int, int]  # (row, column) in the whole grid
    # The unseen area (m²) within find_frontiers' gain_radius_m of the centroid that adjoins
    # this frontier (unknown cells joined to its cells by unknown cells): what looking past it
    # may show; 0 when not asked for.
    gain_m2: float = 0.0


def known_window(grid: FrontierGrid, margin_cells: int = 10) -> Window | None:
    """The cells observed so far, with a margin; None while nothing is."""
    known = grid.occupied_cells | grid.free_cells
    rows = np.flatnonzero(known.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(known.any(axis=0))
    return (max(0, int(rows[0]) - margin_cells), min(grid.cells, int(rows[-1]) + margin_cells + 1),
            max(0, int(cols[0]) - margin_cells), min(grid.cells, int(cols[-1]) + margin_cells + 1))


def frontier_cells(free: npt.NDArray[np.bool_], occupied: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """Free cells with an unknown cell above, below, left or right of them (cells beyond the
    array's edge count as unknown)."""
    unknown = np.pad(~(free | occupied), 1, constant_values=True)
    beside = unknown[:-2, 1:-1] | unknown[2:, 1:-1] | unknown[1:-1, :-2] | unknown[1:-1, 2:]
    return np.asarray(free & beside)


def find_frontiers(grid: FrontierGrid, min_cells: int = 6, window: Window | None = None,
                   gain_radius_m: float | None = None) -> list[Frontier]:
    """The frontiers of ``grid`` (within ``window``, by default all that is known) with at least
    ``min_cells`` cells, in a fixed order: largest first, then by position; with
    ``gain_radius_m``, each with the unseen area it opens on (Frontier.gain_m2)."""
    window = window or known_window(grid)
    if window is None:
        return []
    r0, r1, c0, c1 = window
    cells = frontier_cells(grid.free_cells[r0:r1, c0:c1], grid.occupied_cells[r0:r1, c0:c1])
    labels, count = ndimage.label(cells, structure=EIGHT)
    if count == 0:
        return []
    rows, cols = np.nonzero(labels)
    ids = labels[rows, cols]
    found = []
    sizes = np.bincount(ids, minlength=count + 1)
    sum_r = np.bincount(ids, weights=rows, minlength=count + 1)
    sum_c = np.bincount(ids, weights=cols, minlength=count + 1)
    res, origin = grid.resolution, grid.origin
    for label in range(1, count + 1):
        n = int(sizes[label])
        if n < min_cells:
            continue
        mr, mc = sum_r[label] / n, sum_c[label] / n
        mine = ids == label
        pr, pc = rows[mine], cols[mine]
        nearest = int(np.argmin((pr - mr) ** 2 + (pc - mc) ** 2))
        gr, gc = int(pr[nearest]) + r0, int(pc[nearest]) + c0
        gain = (0.0 if gain_radius_m is None else
                unseen_beside(grid, pr + r0, pc + c0, (mr + r0, mc + c0), gain_radius_m))
        found.append(Frontier(
            cells=n,
            centroid=(origin + (mc + c0 + 0.5) * res, origin + (mr + r0 + 0.5) * res),
            goal=(origin + (gc + 0.5) * res, origin + (gr + 0.5) * res),
            goal_cell=(gr, gc), gain_m2=gain))
    return sorted(found, key=lambda f: (-f.cells, f.goal_cell))


def unseen_beside(grid: FrontierGrid, rows: npt.NDArray[np.intp], cols: npt.NDArray[np.intp],
                  centre: tuple[float, float], radius_m: float) -> float:
    """The unknown area (m²) within ``radius_m`` of ``centre`` (row, column) joined to the
    frontier cells (``rows``, ``cols``) by unknown cells (eight-neighbourhood): a doorway into an
    unseen room opens on much, a gap under a table or beside a chair leg on little, and the
    unknown beyond a wall (not joined) on nothing. Cells off the grid count as unknown."""
    reach = math.ceil(radius_m / grid.resolution)
    mr, mc = math.floor(centre[0] + 0.5), math.floor(centre[1] + 0.5)
    r0, c0 = mr - reach - 1, mc - reach - 1
    size = 2 * reach + 3
    unknown = np.ones((size, size), dtype=bool)
    a0, a1 = max(0, r0), min(grid.cells, r0 + size)
    b0, b1 = max(0, c0), min(grid.cells, c0 + size)
    if a0 < a1 and b0 < b1:
        known = grid.free_cells[a0:a1, b0:b1] | grid.occupied_cells[a0:a1, b0:b1]
        unknown[a0 - r0:a1 - r0, b0 - c0:b1 - c0] = ~known
    yy, xx = np.mgrid[0:size, 0:size]
    unknown &= np.hypot(yy - (centre[0] - r0), xx - (centre[1] - c0)) <= reach
    labels, count = ndimage.label(unknown, structure=EIGHT)
    if count == 0:
        return 0.0
    mine = np.zeros((size, size), dtype=bool)
    lr, lc = rows - r0, cols - c0
    inside = (lr >= 0) & (lr < size) & (lc >= 0) & (lc < size)
    mine[lr[inside], lc[inside]] = True
    touching = np.unique(labels[ndimage.binary_dilation(mine, structure=EIGHT) & unknown])
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    return float(sizes[touching[touching > 0]].sum()) * grid.resolution ** 2


def in_sight(grid: FrontierGrid, start: tuple[float, float], end: tuple[float, float],
             skip_m: float = 0.0, grown_m: float = 0.0) -> bool:
    """Whether the straight line from ``start`` to ``end`` crosses no obstacle farther than
    ``skip_m`` from ``start`` (the robot's own disc may lie under a grown obstacle). The grid's
    obstacles are grown by ``grown_m``: a line through the grown rim alone (past a table's
    corner, along a wall) is not blocked, only one through cells whose neighbours
    ``grown_m`` less a cell away are all occupied too."""
    length = math.dist(start, end)
    res = grid.resolution
    count = max(2, math.ceil(length / (res / 2)) + 1)
    along = np.linspace(0.0, 1.0, count)
    xs = start[0] + along * (end[0] - start[0])
    ys = start[1] + along * (end[1] - start[1])
    xs, ys = xs[along * length > skip_m], ys[along * length > skip_m]
    core = max(0.0, grown_m - res)
    for dx, dy in ((0.0, 0.0), (core, 0.0), (-core, 0.0), (0.0, core), (0.0, -core)):
        rows = np.floor((ys + dy - grid.origin) / res).astype(np.intp)
        cols = np.floor((xs + dx - grid.origin) / res).astype(np.intp)
        inside = (rows >= 0) & (rows < grid.cells) & (cols >= 0) & (cols < grid.cells)
        hit = np.zeros(xs.shape, dtype=bool)
        hit[inside] = grid.occupied_cells[rows[inside], cols[inside]]
        xs, ys = xs[hit], ys[hit]  # samples occupied at every offset so far
        if xs.size == 0:
            return True
    return False


@dataclass(frozen=True)
class TravelField:
    """Geodesic distance (m) from the robot to every cell of ``window``; inf where unreachable."""

    window: Window
    distance: npt.NDArray[np.float64]
    resolution: float
    origin: float

    def at_cell(self, row: int, col: int) -> float:
        r0, r1, c0, c1 = self.window
        if not (r0 <= row < r1 and c0 <= col < c1):
            return math.inf
        return float(self.distance[row - r0, col - c0])

    def at(self, x: float, y: float) -> float:
        return self.at_cell(math.floor((y - self.origin) / self.resolution),
                            math.floor((x - self.origin) / self.resolution))

    def nearest_within(self, x: float, y: float, radius_m: float) -> float:
        """The shortest distance to any cell within ``radius_m`` of (x, y)."""
        r0, r1, c0, c1 = self.window
        res = self.resolution
        ys = self.origin + (np.arange(r0, r1) + 0.5) * res
        xs = self.origin + (np.arange(c0, c1) + 0.5) * res
        rows = np.flatnonzero(np.abs(ys - y) <= radius_m)
        cols = np.flatnonzero(np.abs(xs - x) <= radius_m)
        if rows.size == 0 or cols.size == 0:
            return math.inf
        block = self.distance[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
        gx, gy = np.meshgrid(xs[cols[0]:cols[-1] + 1], ys[rows[0]:rows[-1] + 1])
        inside = np.hypot(gx - x, gy - y) <= radius_m
        return float(block[inside].min()) if inside.any() else math.inf


def travel_field(grid: FrontierGrid, start: tuple[float, float], window: Window,
                 clear_radius_m: float = 0.2, margin_m: float = 0.0) -> TravelField:
    """Fast marching from ``start`` over the cells of ``window`` farther than ``margin_m`` from
    an occupied cell (the planner's own margin, so that what is reachable here is reachable
    for it); the robot's own disc counts as passable (noise may have put a grown obstacle
    over it)."""
    import skfmm

    r0, r1, c0, c1 = window
    res, origin = grid.resolution, grid.origin
    ys = origin + (np.arange(r0, r1) + 0.5) * res
    xs = origin + (np.arange(c0, c1) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    around = np.hypot(gx - start[0], gy - start[1])
    occupied = grid.occupied_cells[r0:r1, c0:c1]
    if margin_m > 0 and occupied.any():
        occupied = ndimage.distance_transform_edt(~occupied) * res < max(res / 2, margin_m)
    blocked = occupied & (around > clear_radius_m)
    seed = around <= max(res, 0.75 * res * math.sqrt(2))
    if not seed.any() or np.all(blocked | seed):
        return TravelField(window, np.full(blocked.shape, math.inf), res, origin)
    phi = np.ma.MaskedArray(np.where(seed, -1.0, 1.0), mask=blocked)
    try:
        distance = skfmm.distance(phi, dx=res)
    except ValueError:  # the start is walled in
        return TravelField(window, np.full(blocked.shape, math.inf), res, origin)
    filled = np.ma.filled(distance, np.inf).astype(np.float64)
    filled[seed] = 0.0
    return TravelField(window, filled, res, origin)


def window_around(grid: FrontierGrid, centre: tuple[float, float], radius_m: float) -> Window:
    """The grid's cells within ``radius_m`` of ``centre`` in x and in y (clipped to the grid)."""
    res, origin = grid.resolution, grid.origin
    lo_col = math.floor((centre[0] - radius_m - origin) / res)
    lo_row = math.floor((centre[1] - radius_m - origin) / res)
    hi_col = math.floor((centre[0] + radius_m - origin) / res) + 1
    hi_row = math.floor((centre[1] + radius_m - origin) / res) + 1
    return (max(0, lo_row), min(grid.cells, hi_row), max(0, lo_col), min(grid.cells, hi_col))


def free_side(grid: FrontierGrid, point: tuple[float, float],
              toward: tuple[float, float]) -> tuple[float, float]:
    """The first point on the line from ``point`` to ``toward`` whose cell is not occupied:
    where an object standing on furniture is walked up to from where it was seen (a book on a
    shelf against a wall is reached from the room it was seen from, not the one behind the
    wall); ``toward`` itself when the whole line is occupied."""
    res = grid.resolution
    count = max(2, math.ceil(math.dist(point, toward) / (res / 2)) + 1)
    for along in np.linspace(0.0, 1.0, count):
        x = point[0] + along * (toward[0] - point[0])
        y = point[1] + along * (toward[1] - point[1])
        row = math.floor((y - grid.origin) / res)
        col = math.floor((x - grid.origin) / res)
        if not (0 <= row < grid.cells and 0 <= col < grid.cells) or not grid.occupied_cells[row, col]:
            return (float(x), float(y))
    return toward


# Evidence per cell: a frame's depth point in it adds HIT, a frame that looks through it takes
# one away, at most EVIDENCE_MAX; OCCUPIED_AT or more is an obstacle (two frames: a stray point
# at a silhouette's edge is not).
HIT = 2
OCCUPIED_AT = 3
EVIDENCE_MAX = 12


class DepthMap(SquareGrid):
    """A passable grid grown from the brain's depth points when it hands the policy no map (the
    policy then runs on the wheel odometry, in its frame): cells under a depth point of the
    robot's height band are obstacles (grown by the robot's radius, as the map's are); cells in
    the camera's view nearer than the first obstacle of their bearing (or ``range_m``) are
    observed free. Same square, cells and indexing as objnav.mapping.MapGrid."""

    def __init__(self, robot_radius_m: float, resolution: float = 0.05, size_m: float = 40.0,
                 range_m: float = 5.0, bin_rad: float = math.radians(2.0)) -> None:
        super().__init__(resolution, size_m, robot_radius_m)
        self.range_m = range_m
        self.bin_rad = bin_rad
        self.hits = np.zeros((self.cells, self.cells), dtype=np.int16)
        self.occupied_cells = np.zeros((self.cells, self.cells), dtype=bool)
        self.free_cells = np.zeros((self.cells, self.cells), dtype=bool)
        self._seen = np.zeros((self.cells, self.cells), dtype=bool)

    def occupied(self, window: Window) -> npt.NDArray[np.bool_]:
        r0, r1, c0, c1 = window
        return np.asarray(self.occupied_cells[r0:r1, c0:c1])

    def _window(self, x: float, y: float, reach: float) -> Window:
        rows, cols = self.index(np.array([x - reach, x + reach]), np.array([y - reach, y + reach]))
        return (max(0, int(rows[0])), min(self.cells, int(rows[1]) + 1),
                max(0, int(cols[0])), min(self.cells, int(cols[1]) + 1))

    def visit(self, x: float, y: float) -> None:
        """The robot stands at (x, y): nothing is within its radius of there (what says so is
        odometry drift or noise), and the cell is free."""
        res = self.resolution
        r0, r1, c0, c1 = self._window(x, y, self.inflated_m + 2 * res)
        ys = self.origin + (np.arange(r0, r1) + 0.5) * res
        xs = self.origin + (np.arange(c0, c1) + 0.5) * res
        gx, gy = np.meshgrid(xs - x, ys - y)
        inside = np.hypot(gx, gy) < self.inflated_m
        block = self.hits[r0:r1, c0:c1]
        if not (block[inside] > 0).any() and self.free_cells[r0:r1, c0:c1][inside].all():
            return
        block[inside] = 0
        self._seen[r0:r1, c0:c1] |= inside
        self._redraw(self._window(x, y, 2 * self.inflated_m + 2 * res))

    def _redraw(self, window: Window) -> None:
        """Occupied (grown) and free cells of ``window`` from the evidence."""
        r0, r1, c0, c1 = window
        res = self.resolution
        pad = math.ceil(self.inflated_m / res) + 1
        p0, p1 = max(0, r0 - pad), min(self.cells, r1 + pad)
        q0, q1 = max(0, c0 - pad), min(self.cells, c1 + pad)
        hit = self.hits[p0:p1, q0:q1] >= OCCUPIED_AT
        grown = (ndimage.distance_transform_edt(~hit) * res < self.inflated_m if hit.any()
                 else np.zeros_like(hit))[r0 - p0:r1 - p0, c0 - q0:c1 - q0]
        self.occupied_cells[r0:r1, c0:c1] = grown
        self.free_cells[r0:r1, c0:c1] = self._seen[r0:r1, c0:c1] & ~grown

    def update(self, points: npt.NDArray[np.float64], x: float, y: float, yaw: float,
               half_fov_rad: float) -> None:
        """One frame: ``points`` (N, 2) in the grid's frame, seen from (x, y) facing ``yaw``."""
        res = self.resolution
        window = self._window(x, y, self.range_m + self.inflated_m + 2 * res)
        r0, r1, c0, c1 = window
        if r0 >= r1 or c0 >= c1:
            return
        bins = max(1, math.ceil(2 * half_fov_rad / self.bin_rad))
        nearest = np.full(bins, self.range_m)
        if points.size:
            dx, dy = points[:, 0] - x, points[:, 1] - y
            bearing = np.remainder(np.arctan2(dy, dx) - yaw + math.pi, 2 * math.pi) - math.pi
            inside = np.abs(bearing) < half_fov_rad
            which = np.clip(((bearing[inside] + half_fov_rad) / self.bin_rad).astype(np.intp), 0,
                            bins - 1)
            np.minimum.at(nearest, which, np.hypot(dx, dy)[inside])
            rows, cols = self.index(points[:, 0], points[:, 1])
            ok = (rows >= 0) & (rows < self.cells) & (cols >= 0) & (cols < self.cells)
            cells = np.unique(rows[ok] * self.cells + cols[ok])
            struck = (cells // self.cells, cells % self.cells)
            self.hits[struck] = np.minimum(self.hits[struck] + HIT, EVIDENCE_MAX)
        ys = self.origin + (np.arange(r0, r1) + 0.5) * res
        xs = self.origin + (np.arange(c0, c1) + 0.5) * res
        gx, gy = np.meshgrid(xs - x, ys - y)
        distance = np.hypot(gx, gy)
        bearing = np.remainder(np.arctan2(gy, gx) - yaw + math.pi, 2 * math.pi) - math.pi
        in_view = np.abs(bearing) < half_fov_rad
        which = np.clip(((bearing + half_fov_rad) / self.bin_rad).astype(np.intp), 0, bins - 1)
        # The cells before the first obstacle of their bearing were looked through: observed
        # free, and evidence of an obstacle there fades (the odometry drifts: walls seen from
        # elsewhere land a little off, and are cleared where the robot looks again).
        through = in_view & (distance < nearest[which] - res)
        self._seen[r0:r1, c0:c1] |= through
        block = self.hits[r0:r1, c0:c1]
        block[through] = np.maximum(block[through], 1) - 1
        self._redraw(window)
