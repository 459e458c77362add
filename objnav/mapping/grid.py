"""The 2-D passable grid read off the OctoMap: occupied, free or unknown per floor cell.

A cell is occupied when an occupied voxel of the robot's height band lies over it, free when
only free voxels of the band were observed over it, unknown when nothing was. The grid is a fixed
square around the map origin; its message is cropped to the cells known so far.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from objnav.mapping.octree import Leaves
from objnav.messages.convert import Grid, Pose
from objnav.planning.grid import SquareGrid

UNKNOWN = -1
FREE = 0
OCCUPIED = 100


class PassableGrid(SquareGrid):
    def __init__(self, resolution_m: float = 0.05, size_m: float = 40.0) -> None:
        super().__init__(resolution_m, size_m)
        self.occupied_cells = np.zeros((self.cells, self.cells), dtype=bool)
        self.free_cells = np.zeros((self.cells, self.cells), dtype=bool)

    # -- geometry shared with the planner --------------------------------------------------------

    def occupied(self, window: tuple[int, int, int, int]) -> npt.NDArray[np.bool_]:
        r0, r1, c0, c1 = window
        return np.asarray(self.occupied_cells[r0:r1, c0:c1])


    def known(self) -> npt.NDArray[np.bool_]:
        return np.asarray(self.occupied_cells | self.free_cells)

    # -- updates -----------------------------------------------------------------------------

    def window(self, low: tuple[float, float], high: tuple[float, float]) -> tuple[int, int, int, int]:
        """Cell bounds (r0, r1, c0, c1) covering the box, clipped to the grid."""
        rows, cols = self.index(np.array([low[0], high[0]]), np.array([low[1], high[1]]))
        return (max(0, int(rows[0])), min(self.cells, int(rows[1]) + 1),
                max(0, int(cols[0])), min(self.cells, int(cols[1]) + 1))

    def redraw(self, window: tuple[int, int, int, int], leaves: Leaves, exact: bool = False) -> None:
        """Recompute the cells of ``window`` from all band leaves over it (the octree's state
        there, not an increment, so the grid always equals a projection of the whole octree).
        ``exact`` False paints a cube that ends before the window (the octree's box query
        returns those one key short of it) as logs recorded before the setting have it: from
        the window's start to as many cells before its far end (a slice's negative stop)."""
        r0, r1, c0, c1 = window
        occupied = np.zeros((r1 - r0, c1 - c0), dtype=bool)
        free = np.zeros_like(occupied)
        res = self.resolution
        half = leaves.sizes / 2.0
        x, y = leaves.centres[:, 0], leaves.centres[:, 1]
        single = leaves.sizes <= res * 1.01
        # Voxels of the grid's own size fall in one cell each: set them all at once.
        rows, cols = self.index(x[single], y[single])
        rows, cols = rows - r0, cols - c0
        inside = (rows >= 0) & (rows < r1 - r0) & (cols >= 0) & (cols < c1 - c0)
        hit = leaves.occupied[single] & inside
        occupied[rows[hit], cols[hit]] = True
        seen = ~leaves.occupied[single] & inside
        free[rows[seen], cols[seen]] = True
        # Pruned free space comes in larger cubes; each covers a block of cells (octree voxel
        # faces lie on multiples of the resolution, as the grid's do).
        big = ~single
        n = np.maximum(1, np.round(leaves.sizes[big] / res)).astype(np.intp)
        col = np.round((x[big] - half[big] - self.origin) / res).astype(np.intp) - c0
        row = np.round((y[big] - half[big] - self.origin) / res).astype(np.intp) - r0
        stop_row, stop_col = np.minimum(r1 - r0, row + n), np.minimum(c1 - c0, col + n)
        if not exact:
            stop_row, stop_col = _slice_stop(stop_row, r1 - r0), _slice_stop(stop_col, c1 - c0)
        blocks = (np.maximum(0, row), stop_row, np.maximum(0, col), stop_col)
        big_occupied = leaves.occupied[big]
        occupied |= _cover(occupied.shape, blocks, big_occupied)
        free |= _cover(free.shape, blocks, ~big_occupied)
        self.set_window(window, occupied, free)

    def set_window(self, window: tuple[int, int, int, int], occupied: npt.NDArray[np.bool_],
                   free: npt.NDArray[np.bool_]) -> None:
        """The cells of ``window`` replaced (occupied wins over free)."""
        r0, r1, c0, c1 = window
        self.occupied_cells[r0:r1, c0:c1] = occupied
        self.free_cells[r0:r1, c0:c1] = free & ~occupied

    # -- output ------------------------------------------------------------------------------

    def bounds(self, margin_cells: int = 4) -> tuple[int, int, int, int] | None:
        """The window of known cells (with a margin), or None while nothing is known."""
        known = self.known()
        rows = np.flatnonzero(known.any(axis=1))
        if rows.size == 0:
            return None
        cols = np.flatnonzero(known.any(axis=0))
        return (max(0, int(rows[0]) - margin_cells), min(self.cells, int(rows[-1]) + margin_cells + 1),
                max(0, int(cols[0]) - margin_cells), min(self.cells, int(cols[-1]) + margin_cells + 1))

    def values(self, window: tuple[int, int, int, int], inflate_m: float = 0.0) -> npt.NDArray[np.int8]:
        """OccupancyGrid values of a window: 100 occupied (grown by ``inflate_m``: cells the
        robot's centre cannot take), 0 free, -1 unknown."""
        r0, r1, c0, c1 = window
        occupied = self.occupied_cells[r0:r1, c0:c1]
        if inflate_m > 0 and occupied.any():
            distance = ndimage.distance_transform_edt(~occupied) * self.resolution
            occupied = distance < inflate_m
        cells = np.full(occupied.shape, UNKNOWN, dtype=np.int8)
        cells[self.free_cells[r0:r1, c0:c1]] = FREE
        cells[occupied] = OCCUPIED
        return cells

    def to_grid(self, stamp_ns: int, frame_id: str, inflate_m: float = 0.0) -> Grid | None:
        window = self.bounds()
        if window is None:
            return None
        r0, _, c0, _ = window
        x0 = self.origin + c0 * self.resolution
        y0 = self.origin + r0 * self.resolution
        return Grid(stamp_ns, frame_id, self.resolution, Pose((x0, y0, 0.0)),
                    self.values(window, inflate_m))


def _slice_stop(stop: npt.NDArray[np.intp], length: int) -> npt.NDArray[np.intp]:
    """Where ``[start:stop]`` stops in an axis of ``length``, as Python reads a negative stop
    (from the end): the cubes were painted with slices, one by one, and so they still are
    without ``exact``, so that logs recorded before it replay to the same grid."""
    return np.where(stop < 0, np.maximum(0, length + stop), stop)


def _cover(shape: tuple[int, int], blocks: tuple[npt.NDArray[np.intp], ...],
           chosen: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """Cells inside any of the chosen blocks (row start, row end, column start, column end),
    painted at once: +1 and -1 at the corners, summed along both axes."""
    rows_lo, rows_hi, cols_lo, cols_hi = (b[chosen] for b in blocks)
    keep = (rows_lo < rows_hi) & (cols_lo < cols_hi)
    rows_lo, rows_hi, cols_lo, cols_hi = (b[keep] for b in (rows_lo, rows_hi, cols_lo, cols_hi))
    corners = np.zeros((shape[0] + 1, shape[1] + 1), dtype=np.intp)
    np.add.at(corners, (rows_lo, cols_lo), 1)
    np.add.at(corners, (rows_lo, cols_hi), -1)
    np.add.at(corners, (rows_hi, cols_lo), -1)
    np.add.at(corners, (rows_hi, cols_hi), 1)
    return np.asarray(corners.cumsum(axis=0).cumsum(axis=1)[:shape[0], :shape[1]] > 0)


def cells_of(grid: Grid) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Centres (x, y) of every cell of a grid message's grid, row-major like its values."""
    rows, cols = grid.cells.shape
    x0, y0, _ = grid.origin.position
    xs = x0 + (np.arange(cols) + 0.5) * grid.resolution
    ys = y0 + (np.arange(rows) + 0.5) * grid.resolution
    gx, gy = np.meshgrid(xs, ys)
    return gx, gy



class MapGrid(SquareGrid):
    """A /map message as the planner reads it: painted into a square around the map origin, its
    occupied cells already grown by ``inflated_m``. Built the same way live and in replay, from
    the message itself, so that both plan over the same cells."""

    def __init__(self, grid: Grid, inflated_m: float, size_m: float = 40.0) -> None:
        super().__init__(grid.resolution, size_m, inflated_m)
        self.occupied_cells = np.zeros((self.cells, self.cells), dtype=bool)
        # Observed free cells (outside the grown obstacles); neither free nor occupied: unknown.
        self.free_cells = np.zeros((self.cells, self.cells), dtype=bool)
        self.stamp_ns = grid.stamp_ns
        rows, cols = grid.cells.shape
        x0, y0, _ = grid.origin.position
        c0 = round((x0 - self.origin) / self.resolution)
        r0 = round((y0 - self.origin) / self.resolution)
        # Clip the message's window to the square (a map larger than it loses its rim).
        dr0, dc0 = max(0, -r0), max(0, -c0)
        dr1, dc1 = min(rows, self.cells - r0), min(cols, self.cells - c0)
        if dr0 < dr1 and dc0 < dc1:
            values = grid.cells[dr0:dr1, dc0:dc1]
            self.occupied_cells[r0 + dr0:r0 + dr1, c0 + dc0:c0 + dc1] = values == OCCUPIED
            self.free_cells[r0 + dr0:r0 + dr1, c0 + dc0:c0 + dc1] = values == FREE

    def occupied(self, window: tuple[int, int, int, int]) -> npt.NDArray[np.bool_]:
        r0, r1, c0, c1 = window
        return np.asarray(self.occupied_cells[r0:r1, c0:c1])

