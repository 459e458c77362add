"""Voxel-grid down-sampling: one point per occupied voxel, at the centroid of its points."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Points = npt.NDArray[np.float64]


def voxel_down_sample(points: Points, voxel_m: float) -> Points:
    """Open3D's voxel filter (the centroid of the points in each voxel), in a canonical order so
    that what follows sees the same sequence whatever order Open3D's hash map kept."""
    if len(points) == 0:
        return np.zeros((0, 3))
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(points)))
    down = np.asarray(cloud.voxel_down_sample(voxel_m).points, dtype=np.float64)
    order = np.lexsort((down[:, 2], down[:, 1], down[:, 0]))
    return np.ascontiguousarray(down[order])
