"""The robot's height band as a dense volume of occupancy log-odds, updated by ray casting in
numpy: the passable grid's source without reading the octree's leaves back one by one (which
pyoctomap does through a Python iterator, a few microseconds a leaf, most of the mapping's cost).

The update follows OctoMap's (``insertPointCloud`` with ``discretize``): the ends snapped to
voxel centres, each voxel updated at most once a scan, a hit where a ray ends within the range,
a miss along every ray before its end voxel, hits winning over misses, log-odds clamped. Rays
are walked in steps of half a voxel (OctoMap walks every voxel a ray touches, so a corner a
ray only grazes may be missed here): the grid it gives is close to the octree's, not the same.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from objnav.mapping.voxel import Points
from objnav.planning.grid import SquareGrid

# OctoMap's defaults: hit 0.7, miss 0.4, clamped to 0.12 .. 0.97, occupied from 0.5.
HIT = np.float32(math.log(0.7 / 0.3))
MISS = np.float32(math.log(0.4 / 0.6))
CLAMP_MIN = np.float32(math.log(0.12 / 0.88))
CLAMP_MAX = np.float32(math.log(0.97 / 0.03))


class BandVolume:
    """Log-odds of the band's voxels over a square grid (layers z, rows y, columns x), with
    which voxels were ever observed."""

    def __init__(self, grid: SquareGrid, band_min_m: float, band_max_m: float) -> None:
        self.grid = grid
        res = grid.resolution
        # The layers the octree's box query over the band returns (its keys of both bounds).
        self.z0 = math.floor(band_min_m / res)
        self.z1 = math.floor(band_max_m / res) + 1
        shape = (self.z1 - self.z0, grid.cells, grid.cells)
        self.log_odds = np.zeros(shape, dtype=np.float32)
        self.known = np.zeros(shape, dtype=bool)

    def insert(self, points: Points, origin: npt.NDArray[np.float64], max_range_m: float,
               window: tuple[int, int, int, int]) -> None:
        """Ray-cast the cloud from ``origin`` into the voxels of ``window`` (rows and columns
        that hold every ray)."""
        if len(points) == 0:
            return
        res = self.grid.resolution
        r0, r1, c0, c1 = window
        shape = (self.z1 - self.z0, r1 - r0, c1 - c0)
        # Ends snapped to voxel centres, once each (OctoMap's discretised insertion).
        keys = np.floor(points / res).astype(np.int64)
        low_key = keys.min(axis=0)
        span = keys.max(axis=0) - low_key + 1
        shifted = keys - low_key
        flat_keys = (shifted[:, 0] * span[1] + shifted[:, 1]) * span[2] + shifted[:, 2]
        keys = keys[np.unique(flat_keys, return_index=True)[1]]
        direction = (keys + 0.5) * res - origin
        length = np.sqrt(np.einsum("ij,ij->i", direction, direction))
        keep = length > 1e-9
        keys, direction, length = keys[keep], direction[keep], length[keep]
        hit = length <= max_range_m
        unit = direction / length[:, None]
        # Only the stretch of each ray inside the band's layers is walked.
        reach = np.minimum(length, max_range_m)
        low, high = self.z0 * res - origin[2], self.z1 * res - origin[2]
        rising = unit[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_a, t_b = low / rising, high / rising
        level = rising == 0
        inside_now = low <= 0 < high
        t_in = np.where(level, 0.0 if inside_now else np.inf, np.maximum(0.0, np.minimum(t_a, t_b)))
        t_out = np.minimum(reach, np.where(level, np.inf if inside_now else 0.0,
                                           np.maximum(t_a, t_b)))
        step = res / 2
        first = np.floor(t_in / step).astype(np.intp)
        counts = np.maximum(0, np.ceil(t_out / step).astype(np.intp) - first)
        # Positions in voxels: the origin's plus the sample's number times the step's.
        number = sample_numbers(first, counts)
        start, pace = origin / res, unit * (step / res)
        free = self._inside(sample_keys(start, pace, number, counts), shape, window)
        ends = self._index(list(keys.T.astype(np.int32)), shape, window)
        # The end voxel of a ray in range is a hit, and hits win: nothing to skip here.
        missed = np.zeros(shape[0] * shape[1] * shape[2], dtype=bool)
        missed[free] = True
        hits = np.zeros_like(missed)
        hits[ends[hit & (ends >= 0)]] = True
        missed &= ~hits
        missed, hits = missed.reshape(shape), hits.reshape(shape)
        odds = self.log_odds[:, r0:r1, c0:c1]
        odds[missed] = np.maximum(CLAMP_MIN, odds[missed] + MISS)
        odds[hits] = np.minimum(CLAMP_MAX, odds[hits] + HIT)
        self.known[:, r0:r1, c0:c1] |= missed | hits

    def _index(self, keys: list[npt.NDArray[np.int32]], shape: tuple[int, int, int],
               window: tuple[int, int, int, int]) -> npt.NDArray[np.int32]:
        """Flat indices into the window's voxels of ``keys`` (voxel indices x, y, z); -1 for
        keys outside it."""
        r0, _, c0, _ = window
        cell = round(-self.grid.origin / self.grid.resolution)
        layer, row, col = keys[2] - self.z0, keys[1] + (cell - r0), keys[0] + (cell - c0)
        inside = ((layer >= 0) & (layer < shape[0]) & (row >= 0) & (row < shape[1])
                  & (col >= 0) & (col < shape[2]))
        return np.where(inside, (layer * shape[1] + row) * shape[2] + col, -1).astype(np.int32)

    def _inside(self, keys: list[npt.NDArray[np.int32]], shape: tuple[int, int, int],
                window: tuple[int, int, int, int]) -> npt.NDArray[np.int32]:
        """The flat indices of ``_index`` of the keys inside the window, in their order (the
        keys' arrays are reused)."""
        r0, _, c0, _ = window
        cell = round(-self.grid.origin / self.grid.resolution)
        layer, row, col = keys[2], keys[1], keys[0]
        layer -= self.z0
        row += cell - r0
        col += cell - c0
        # As unsigned, a negative index is over any bound: one test for both ends.
        inside = layer.view(np.uint32) < shape[0]
        inside &= row.view(np.uint32) < shape[1]
        inside &= col.view(np.uint32) < shape[2]
        layer *= shape[1]
        layer += row
        layer *= shape[2]
        layer += col
        return layer[inside]

    def project(self, window: tuple[int, int, int, int]
                ) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        """Occupied and free cells of ``window``: occupied where an observed voxel of the band
        is occupied, free where voxels were observed and none is."""
        r0, r1, c0, c1 = window
        known = self.known[:, r0:r1, c0:c1]
        occupied = np.asarray((known & (self.log_odds[:, r0:r1, c0:c1] >= 0)).any(axis=0))
        return occupied, np.asarray(known.any(axis=0) & ~occupied)


def sample_numbers(first: npt.NDArray[np.intp], counts: npt.NDArray[np.intp]
                   ) -> npt.NDArray[np.float32]:
    """Ray by ray, the numbers first .. first + count - 1 of its samples, plus a half, as
    float32: ``(np.arange(total) - np.repeat(offset - first, counts)).astype(np.float32) +
    0.5`` (offset: where each ray's samples begin), in 32-bit integers (exact below 2^24,
    float32's exact integers)."""
    offset = np.cumsum(counts) - counts
    number = np.arange(int(offset[-1] + counts[-1]) if len(counts) else 0, dtype=np.int32)
    number -= np.repeat((offset - first).astype(np.int32), counts)
    result = number.astype(np.float32)
    result += np.float32(0.5)
    return result


def sample_keys(start: npt.NDArray[np.float64], pace: npt.NDArray[np.float64],
                number: npt.NDArray[np.float32], counts: npt.NDArray[np.intp]
                ) -> list[npt.NDArray[np.int32]]:
    """Per axis k, the voxel index of every sample: ``np.floor(start[k] + pace[ray, k]
    .astype(np.float32) * number).astype(np.int32)`` with ``ray`` each sample's ray
    (``np.repeat(np.arange(rays), counts)``): the product in float32, the sum in float64, as
    that expression rounds them; the per-ray paces repeated rather than gathered."""
    keys = []
    total = len(number)
    scaled = np.empty(total, dtype=np.float32)
    position = np.empty(total, dtype=np.float64)
    for k in range(3):
        np.multiply(np.repeat(pace[:, k].astype(np.float32), counts), number, out=scaled)
        np.add(scaled, start[k], out=position)
        np.floor(position, out=position)
        keys.append(position.astype(np.int32))
    return keys
