"""Voxel filter, octree, passable grid and the mapper, on geometry whose answer is known."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from objnav.mapping import FREE, OCCUPIED, UNKNOWN, Mapper, MappingConfig, MappingError, OccupancyOctree
from objnav.mapping.grid import MapGrid, PassableGrid
from objnav.mapping.voxel import voxel_down_sample
from objnav.messages.convert import Intrinsics
from objnav.slam.geometry import camera_in_base


def test_the_voxel_filter_keeps_the_centroid() -> None:
    rng = np.random.default_rng(1)
    inside = rng.uniform(0.01, 0.03, size=(20, 3))  # one voxel of the lattice Open3D lays
    other = np.array([[0.31, 0.32, 0.33]])
    down = voxel_down_sample(np.vstack([other, inside]), 0.05)
    assert len(down) == 2
    assert np.allclose(down[0], inside.mean(axis=0)) and np.allclose(down[1], other[0])
    assert voxel_down_sample(np.zeros((0, 3)), 0.05).shape == (0, 3)


def wall_cloud(x: float = 2.0) -> np.ndarray:
    """A wall at x (m), 0..1.5 m high, from y = -1 to 1, sampled every 2 cm, plus floor."""
    ys, zs = np.meshgrid(np.arange(-1.0, 1.0, 0.02), np.arange(0.0, 1.5, 0.02))
    wall = np.column_stack([np.full(ys.size, x), ys.ravel(), zs.ravel()])
    xs, ys = np.meshgrid(np.arange(0.3, x, 0.02), np.arange(-0.3, 0.3, 0.02))
    floor = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
    return np.vstack([wall, floor])


def test_grid_cells_from_known_geometry() -> None:
    octree = OccupancyOctree(0.05)
    cloud = voxel_down_sample(wall_cloud(), 0.05)
    octree.insert(cloud, (0.0, 0.0, 0.8), max_range_m=5.0)
    grid = PassableGrid(0.05, 10.0)
    window = grid.window((-0.5, -1.5), (2.5, 1.5))
    grid.redraw(window, octree.leaves((-0.5, -1.5, 0.1), (2.5, 1.5, 1.0)))
    values = grid.values(window)

    def at(x: float, y: float) -> int:
        row, col = grid.index(np.array([x]), np.array([y]))
        return int(values[int(row[0]) - window[0], int(col[0]) - window[2]])

    assert at(2.02, 0.0) == OCCUPIED and at(2.02, 0.6) == OCCUPIED
    assert at(1.0, 0.0) == FREE and at(1.8, 0.1) == FREE  # seen through on the way to the wall
    assert at(2.4, 0.0) == UNKNOWN and at(1.0, 1.4) == UNKNOWN  # behind the wall, out of view
    inflated = grid.values(window, inflate_m=0.18)
    assert at(2.02, 0.0) == OCCUPIED
    row, col = grid.index(np.array([1.87]), np.array([0.0]))
    assert inflated[int(row[0]) - window[0], int(col[0]) - window[2]] == OCCUPIED
    assert values[int(row[0]) - window[0], int(col[0]) - window[2]] == FREE


def test_the_mapper_builds_the_grid_from_a_depth_image() -> None:
    intrinsics = Intrinsics(64, 48, 55.4, 55.4, 31.5, 23.5)
    pose = camera_in_base(0.8, 0.0)  # level camera at the map origin, looking along +x
    depth = np.full((48, 64), 2000, dtype=np.uint16)  # a wall 2 m ahead fills the view
    mapper = Mapper(MappingConfig(pixel_stride=1, robot_radius_m=0.1))
    mapper.integrate(depth, intrinsics, pose)
    grid = mapper.grid_message(7)
    assert grid is not None and grid.stamp_ns == 7 and grid.frame_id == "map"
    x0, y0, _ = grid.origin.position

    def at(x: float, y: float) -> int:
        return int(grid.cells[math.floor((y - y0) / grid.resolution),
                              math.floor((x - x0) / grid.resolution)])

    assert at(2.02, 0.0) == OCCUPIED and at(1.0, 0.0) == FREE and at(1.97, 0.0) == OCCUPIED
    planning = MapGrid(grid, inflated_m=0.1)
    row, col = planning.index(np.array([2.02]), np.array([0.0]))
    assert planning.occupied((int(row[0]), int(row[0]) + 1, int(col[0]), int(col[0]) + 1)).all()


def test_the_octree_writes_and_reads_binary(tmp_path: Path) -> None:
    octree = OccupancyOctree(0.05)
    octree.insert(voxel_down_sample(wall_cloud(), 0.05), (0.0, 0.0, 0.8), 5.0)
    path = tmp_path / "map.bt"
    octree.write_binary(path)
    back = OccupancyOctree.read_binary(path)
    assert back.resolution_m == pytest.approx(0.05) and back.leaf_count == octree.leaf_count
    assert not list(tmp_path.glob(".*partial"))
    (tmp_path / "bad.bt").write_bytes(b"not an octree")
    with pytest.raises(MappingError, match=r"bad\.bt"):
        OccupancyOctree.read_binary(tmp_path / "bad.bt")
    with pytest.raises(MappingError, match="band"):
        MappingConfig(band_min_m=1.0, band_max_m=0.5)
