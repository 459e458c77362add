"""The 3-D map: an OctoMap (pyoctomap) of occupied and free space, updated by ray casting."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from objnav.mapping.errors import MappingError
from objnav.mapping.voxel import Points


@dataclass(frozen=True)
class Leaves:
    """Leaf voxels of the octree: centres (N, 3), edge lengths (N,), occupied (N,)."""

    centres: Points
    sizes: npt.NDArray[np.float64]
    occupied: npt.NDArray[np.bool_]


class OccupancyOctree:
    def __init__(self, resolution_m: float = 0.05) -> None:
        import pyoctomap

        if not 0.005 <= resolution_m <= 1.0:
            raise MappingError(f"octree resolution {resolution_m} m is outside 0.005 .. 1 m")
        self.resolution_m = resolution_m
        self._tree = pyoctomap.OcTree(resolution_m)

    def insert(self, points: Points, origin: tuple[float, float, float], max_range_m: float) -> None:
        """Ray-cast a cloud from the sensor origin: free along each ray, occupied at its end
        (rays longer than ``max_range_m`` mark free space only)."""
        if len(points) == 0:
            return
        self._tree.insertPointCloud(np.ascontiguousarray(points, dtype=np.float64),
                                    np.asarray(origin, dtype=np.float64), max_range=max_range_m,
                                    discretize=True)

    def leaves(self, low: tuple[float, float, float], high: tuple[float, float, float]) -> Leaves:
        centres: list[list[float]] = []
        sizes: list[float] = []
        occupied: list[bool] = []
        tree = self._tree
        for leaf in tree.begin_leafs_bbx(np.asarray(low, dtype=np.float64),
                                         np.asarray(high, dtype=np.float64)):
            centres.append(leaf.getCoordinate())
            sizes.append(leaf.getSize())
            occupied.append(bool(tree.isNodeOccupied(leaf)))
        if not centres:
            return Leaves(np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool))
        return Leaves(np.asarray(centres, dtype=np.float64), np.asarray(sizes, dtype=np.float64),
                      np.asarray(occupied, dtype=bool))

    @property
    def leaf_count(self) -> int:
        return int(self._tree.getNumLeafNodes())

    @property
    def memory_bytes(self) -> int:
        return int(self._tree.memoryUsage())

    def write_binary(self, path: Path) -> None:
        """The OctoMap binary format (.bt, as octomap's tools and ROS' octomap_server read), written
        to a temporary file beside ``path`` and moved into place."""
        temporary = path.with_name(f".{path.name}.partial")
        if not self._tree.writeBinary(str(temporary)):
            raise MappingError(f"{path}: octomap could not write the file")
        os.replace(temporary, path)

    @classmethod
    def read_binary(cls, path: Path) -> OccupancyOctree:
        import pyoctomap

        if not path.is_file():
            raise MappingError(f"{path}: no such octree file")
        tree = pyoctomap.OcTree(0.1)
        if not tree.readBinary(str(path)):
            raise MappingError(f"{path}: not an OctoMap binary (.bt) file")
        octree = cls.__new__(cls)
        octree.resolution_m = float(tree.getResolution())
        octree._tree = tree
        return octree
