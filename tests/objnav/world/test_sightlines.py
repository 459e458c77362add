"""The cells that see a target: within the radius, no wall on the line to its centre."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from objnav.world.reachability import free_space
from objnav.world.scene import load_scene
from objnav.world.starts import target_footprints
from tests.recorders.sim.scenes import write
from tests.recorders.sim.test_paths import TWO_ROOMS


def test_cells_behind_a_wall_do_not_see_the_target(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, TWO_ROOMS))
    space = free_space(scene, 0.18)
    assert space.walls is not None and space.walls.any()
    (cup,) = target_footprints(scene, "cup")
    seeing = space.viewing(cup, 1.0)
    west, east = space.cell(2.6, 3.0), space.cell(3.9, 3.0)  # 0.8 and 0.45 m from the cup
    assert space.free[west] and not seeing[west]
    assert seeing[east]
    rows, cols = np.nonzero(seeing)
    assert all(space.centre(int(r), int(c))[0] > 3.0 for r, c in zip(rows, cols, strict=True))
    # Without the walls every free cell within the radius counts, the west room's too.
    assert replace(space, walls=None).viewing(cup, 1.0)[west]
    # The walls travel with the wide free space the starts are drawn on.
    assert space.passable().walls is space.walls
