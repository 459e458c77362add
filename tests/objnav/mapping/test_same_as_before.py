"""The mapping's faster paths compute what the slower ones did, to the bit: the voxel filter
against Open3D's, the pruned cubes painted at once against one by one (a cube ending before the
window too, as it was painted before the exact redraw)."""

from __future__ import annotations

import numpy as np
import open3d as o3d

from objnav.mapping import MappingConfig
from objnav.mapping.grid import PassableGrid
from objnav.mapping.octree import Leaves
from objnav.mapping.voxel import voxel_down_sample


def open3d_down_sample(points: np.ndarray, voxel_m: float) -> np.ndarray:
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.ascontiguousarray(points)))
    down = np.asarray(cloud.voxel_down_sample(voxel_m).points, dtype=np.float64)
    return down[np.lexsort((down[:, 2], down[:, 1], down[:, 0]))]


def test_the_voxel_filter_is_open3ds_to_the_bit() -> None:
    rng = np.random.default_rng(7)
    for trial in range(60):
        points = rng.normal(size=(int(rng.integers(1, 5000)), 3)) * rng.uniform(0.05, 4.0)
        if trial % 2:  # on and around voxel faces, where the floor decides
            points = np.round(points / 0.05) * 0.05 + 0.025 * rng.integers(-1, 2, points.shape)
        voxel = float(rng.choice([0.05, 0.1, 0.03]))
        ours, theirs = voxel_down_sample(points, voxel), open3d_down_sample(points, voxel)
        assert ours.shape == theirs.shape
        assert np.array_equal(ours.view(np.uint64), theirs.view(np.uint64))


def test_pruned_cubes_paint_their_blocks_as_one_by_one() -> None:
    rng = np.random.default_rng(11)
    res = 0.05
    grids = {exact: PassableGrid(res, 10.0) for exact in (False, True)}
    stray = 0
    for _ in range(40):
        n = int(rng.integers(1, 300))
        sizes = res * rng.choice([1, 2, 4, 8, 16], size=n).astype(np.float64)
        # Cube faces on multiples of the resolution, around, across and before the window.
        corners = np.round(rng.uniform(-1.5, 1.5, size=(n, 2)) / res) * res
        centres = np.column_stack([corners + sizes[:, None] / 2, rng.uniform(0.1, 1.0, n)])
        leaves = Leaves(centres, sizes, rng.random(n) < 0.3)
        for exact, grid in grids.items():
            window = grid.window((-1.0, -0.8), (0.9, 1.1))
            grid.redraw(window, leaves, exact=exact)
            r0, r1, c0, c1 = window
            occupied = np.zeros((r1 - r0, c1 - c0), dtype=bool)
            free = np.zeros_like(occupied)
            for k in range(n):  # the loop the painting replaced
                target = occupied if leaves.occupied[k] else free
                if sizes[k] <= res * 1.01:
                    row, col = grid.index(centres[k:k + 1, 0], centres[k:k + 1, 1])
                    row_k, col_k = int(row[0]) - r0, int(col[0]) - c0
                    if 0 <= row_k < r1 - r0 and 0 <= col_k < c1 - c0:
                        target[row_k, col_k] = True
                    continue
                cells = max(1, round(sizes[k] / res))
                col_k = round((centres[k, 0] - sizes[k] / 2 - grid.origin) / res) - c0
                row_k = round((centres[k, 1] - sizes[k] / 2 - grid.origin) / res) - r0
                row_stop, col_stop = min(r1 - r0, row_k + cells), min(c1 - c0, col_k + cells)
                if row_stop < 0 or col_stop < 0:
                    stray += 1
                    if exact:  # it ends before the window: nothing of it is inside
                        continue
                target[max(0, row_k):row_stop, max(0, col_k):col_stop] = True
            assert np.array_equal(grid.occupied_cells[r0:r1, c0:c1], occupied)
            assert np.array_equal(grid.free_cells[r0:r1, c0:c1], free & ~occupied)
    assert stray > 0  # the case where the two differ did come up


def test_episodes_redraw_exactly_and_old_configurations_as_before() -> None:
    import json

    from objnav.episode import EpisodeConfig, episode_brain

    assert EpisodeConfig().exact_map_redraw and not MappingConfig().exact_redraw
    values = json.loads(EpisodeConfig().to_json())
    del values["exact_map_redraw"]
    old = EpisodeConfig.from_json(json.dumps(values))
    assert not old.exact_map_redraw
    for config, exact in ((EpisodeConfig(), True), (old, False)):
        mapper = episode_brain(config, {1: "cup"}).mapper
        assert mapper is not None and mapper.config.exact_redraw is exact
