"""Voxel-grid down-sampling: one point per occupied voxel, at the centroid of its points."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Points = npt.NDArray[np.float64]


def voxel_down_sample(points: Points, voxel_m: float) -> Points:
    """Open3D's voxel filter (``PointCloud.voxel_down_sample``) to the bit, in a canonical order
    so that what follows sees the same sequence whatever order a hash map would keep.

    Computed here as Open3D computes it, without importing Open3D (a second on every start of
    a mapping brain): voxels counted from the cloud's minimum less half a voxel, each point's
    voxel the floor of its offset over the voxel size, the centroid the sum of its points in
    their order divided by their count (``np.bincount`` adds in input order, as Open3D does)."""
    if len(points) == 0:
        return np.zeros((0, 3))
    points = np.ascontiguousarray(points, dtype=np.float64)
    bound = points.min(axis=0) - voxel_m * 0.5
    index = np.floor((points - bound) / voxel_m).astype(np.int64)
    span = index.max(axis=0) + 1
    flat = (index[:, 0] * span[1] + index[:, 1]) * span[2] + index[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.column_stack([np.bincount(inverse, weights=points[:, k], minlength=len(counts))
                            for k in range(3)])
    down = sums / counts[:, None].astype(np.float64)
    order = np.lexsort((down[:, 2], down[:, 1], down[:, 0]))
    return np.ascontiguousarray(down[order])
