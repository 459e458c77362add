"""The band volume: the passable grid ray-cast in numpy, against known geometry and against the
grid read off the octree's leaves; the octree it defers is the one the leaves' mapper builds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from objnav.episode import EpisodeConfig, episode_brain
from objnav.mapping import FREE, OCCUPIED, UNKNOWN, Mapper, MappingConfig
from objnav.mapping.band import BandVolume, sample_keys, sample_numbers
from objnav.mapping.grid import PassableGrid
from objnav.mapping.voxel import voxel_down_sample
from objnav.messages.convert import Intrinsics
from objnav.slam.geometry import camera_in_base
from tests.objnav.mapping.test_mapping import wall_cloud


def band_grid(clouds: list[np.ndarray], origin: tuple[float, float, float]
              ) -> tuple[PassableGrid, tuple[int, int, int, int]]:
    grid = PassableGrid(0.05, 10.0)
    band = BandVolume(grid, 0.1, 1.0)
    window = grid.window((-0.5, -1.5), (3.5, 1.5))
    for cloud in clouds:
        band.insert(voxel_down_sample(cloud, 0.05), np.array(origin), 5.0, window)
        grid.set_window(window, *band.project(window))
    return grid, window


def test_the_band_volume_draws_known_geometry() -> None:
    grid, window = band_grid([wall_cloud()], (0.0, 0.0, 0.8))
    values = grid.values(window)

    def at(x: float, y: float) -> int:
        row, col = grid.index(np.array([x]), np.array([y]))
        return int(values[int(row[0]) - window[0], int(col[0]) - window[2]])

    assert at(2.02, 0.0) == OCCUPIED and at(2.02, 0.6) == OCCUPIED
    assert at(1.0, 0.0) == FREE and at(1.8, 0.1) == FREE
    assert at(2.4, 0.0) == UNKNOWN and at(1.0, 1.4) == UNKNOWN


def test_a_wall_that_moved_is_cleared_by_the_rays_through_it() -> None:
    # Seen once at 2 m, then four times at 3 m: the misses outweigh the one hit, as in OctoMap.
    grid, window = band_grid([wall_cloud(2.0)] + [wall_cloud(3.0)] * 4, (0.0, 0.0, 0.8))
    values = grid.values(window)
    row, col = grid.index(np.array([2.02, 3.02]), np.array([0.0, 0.0]))
    assert values[int(row[0]) - window[0], int(col[0]) - window[2]] == FREE
    assert values[int(row[1]) - window[0], int(col[1]) - window[2]] == OCCUPIED
    once, _ = band_grid([wall_cloud(2.0), wall_cloud(3.0)], (0.0, 0.0, 0.8))
    assert once.occupied_cells[int(row[0]), int(col[0])]  # one miss does not clear a hit


def turning_mapper(band_volume: bool) -> Mapper:
    intrinsics = Intrinsics(64, 48, 55.4, 55.4, 31.5, 23.5)
    rows = np.arange(48)[:, None].repeat(64, axis=1)
    # A wall 2.5 m ahead over the top, the floor nearer down the image.
    depth = np.where(rows < 30, 2500, 1200 + 40 * (47 - rows)).astype(np.uint16)
    mapper = Mapper(MappingConfig(pixel_stride=1, band_volume=band_volume))
    for k in range(8):
        yaw = 0.2 * k
        pose = camera_in_base(0.8, 0.26)
        turn = np.eye(4)
        turn[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
        turn[:2, 3] = 0.1 * k, 0.05 * k
        mapper.integrate(depth, intrinsics, turn @ pose)
    return mapper


def test_the_band_volume_grid_is_close_to_the_octrees_and_the_octree_the_same(
        tmp_path: Path) -> None:
    leaves, band = turning_mapper(False), turning_mapper(True)
    state = {name: np.where(m.grid.occupied_cells, 2, np.where(m.grid.free_cells, 1, 0))
             for name, m in (("leaves", leaves), ("band", band))}
    known = (state["leaves"] > 0) | (state["band"] > 0)
    assert known.sum() > 1000
    assert np.mean(state["leaves"][known] == state["band"][known]) > 0.98
    occupied = state["leaves"] == 2, state["band"] == 2
    assert (occupied[0] & occupied[1]).sum() / (occupied[0] | occupied[1]).sum() > 0.95
    # The deferred octree holds every keyframe, as the one filled keyframe by keyframe does.
    band.octree.write_binary(tmp_path / "deferred.bt")
    leaves.octree.write_binary(tmp_path / "each.bt")
    assert (tmp_path / "deferred.bt").read_bytes() == (tmp_path / "each.bt").read_bytes()
    assert band.octree.leaf_count == leaves.octree.leaf_count > 1000
    assert band.keyframes == leaves.keyframes == 8


def test_new_episodes_map_on_the_band_volume_and_old_configurations_on_the_leaves() -> None:
    assert EpisodeConfig().map_band_volume and not MappingConfig().band_volume
    values = json.loads(EpisodeConfig().to_json())
    del values["map_band_volume"]
    old = EpisodeConfig.from_json(json.dumps(values))
    assert not old.map_band_volume
    for config, band in ((EpisodeConfig(), True), (old, False)):
        mapper = episode_brain(config, {1: "cup"}).mapper
        assert mapper is not None and mapper.config.band_volume is band
        assert (mapper.band is not None) is band


def test_the_samples_of_the_rays_are_numbered_and_placed_as_the_gathering_expression_did() -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        rays = int(rng.integers(0, 300))
        first = rng.integers(0, 50, rays).astype(np.intp)
        counts = rng.integers(0, 140, rays).astype(np.intp)
        ray = np.repeat(np.arange(rays, dtype=np.intp), counts)
        offset = np.cumsum(counts) - counts
        expected = (np.arange(len(ray)) - np.repeat(offset - first, counts)).astype(np.float32) + 0.5
        number = sample_numbers(first, counts)
        assert number.dtype == np.float32
        np.testing.assert_array_equal(number, expected)
        start = rng.uniform(-400.0, 400.0, 3)
        unit = rng.normal(size=(rays, 3))
        pace = unit / np.maximum(np.linalg.norm(unit, axis=1, keepdims=True), 1e-9) * 0.5
        keys = sample_keys(start, pace, number, counts)
        for k in range(3):
            reference = np.floor(start[k] + pace[ray, k].astype(np.float32) * expected).astype(np.int32)
            assert keys[k].dtype == np.int32
            np.testing.assert_array_equal(keys[k], reference)


def test_the_keys_inside_a_window_are_the_indexed_ones_that_are_not_minus_one() -> None:
    rng = np.random.default_rng(12)
    grid = PassableGrid(0.05, 10.0)
    band = BandVolume(grid, 0.1, 1.0)
    window = grid.window((-0.5, -1.5), (3.5, 1.5))
    r0, r1, c0, c1 = window
    shape = (band.z1 - band.z0, r1 - r0, c1 - c0)
    keys = [rng.integers(-150, 150, 5000).astype(np.int32) for _ in range(2)]
    keys.append(rng.integers(-5, 30, 5000).astype(np.int32))
    indexed = band._index(keys, shape, window)
    assert 0 < int((indexed >= 0).sum()) < len(indexed)
    inside = band._inside([k.copy() for k in keys], shape, window)
    np.testing.assert_array_equal(inside, indexed[indexed >= 0])
