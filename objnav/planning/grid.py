"""A 2-D grid of obstacle evidence in the odometry frame, grown from depth points."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

Points = npt.NDArray[np.float64]


class PlanningGrid(Protocol):
    """What the planner reads: a square grid of cells, ``cells`` on a side, ``origin`` (m) at the
    corner of cell (0, 0) in x and y alike; cells not reported occupied count as free."""

    resolution: float
    cells: int
    origin: float
    inflated_m: float  # how far occupied cells are already grown (the planner grows the rest)

    def index(self, x: Points, y: Points) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]: ...

    def occupied(self, window: tuple[int, int, int, int]) -> npt.NDArray[np.bool_]: ...


class SquareGrid:
    """A square of ``cells`` x ``cells`` cells of ``resolution`` m around the frame's origin,
    row = y, column = x; what the planner's, the map's and the policies' grids share."""

    def __init__(self, resolution: float = 0.05, size_m: float = 40.0,
                 inflated_m: float = 0.0) -> None:
        self.resolution = resolution
        self.cells = round(size_m / resolution)
        self.origin = -size_m / 2.0  # the frame's origin sits in the middle
        self.inflated_m = inflated_m

    def index(self, x: Points, y: Points) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        col = np.floor((x - self.origin) / self.resolution).astype(np.intp)
        row = np.floor((y - self.origin) / self.resolution).astype(np.intp)
        return row, col

    def centre(self, row: int, col: int) -> tuple[float, float]:
        return (self.origin + (col + 0.5) * self.resolution,
                self.origin + (row + 0.5) * self.resolution)


class ObstacleGrid(SquareGrid):
    """Cells that ever held a depth point in the robot's height band (unknown counts as free)."""

    def __init__(self, resolution: float = 0.05, size_m: float = 40.0) -> None:
        super().__init__(resolution, size_m)
        self.hits = np.zeros((self.cells, self.cells), dtype=np.uint16)

    def add(self, points: Points) -> None:
        """Add (N, 2) obstacle points (x, y in the odometry frame)."""
        if points.size == 0:
            return
        row, col = self.index(points[:, 0], points[:, 1])
        inside = (row >= 0) & (row < self.cells) & (col >= 0) & (col < self.cells)
        np.add.at(self.hits, (row[inside], col[inside]), 1)
        np.minimum(self.hits, 1000, out=self.hits)

    def occupied(self, window: tuple[int, int, int, int], min_hits: int = 2) -> npt.NDArray[np.bool_]:
        r0, r1, c0, c1 = window
        return np.asarray(self.hits[r0:r1, c0:c1] >= min_hits)
