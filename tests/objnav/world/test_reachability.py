"""Free space at the robot's width and at the width of a path: the exact clearance field, the
regions wide enough to drive through, and the cells a robot can leave for a target."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from objnav.world.geometry import clearance
from objnav.world.reachability import PATH_CLEARANCE_M, free_space
from objnav.world.scene import load_scene
from objnav.world.starts import target_footprints
from tests.recorders.sim.scenes import write

RADIUS = 0.18
# A pocket between two cabinets along the west wall, closed towards the room but for a 0.45 m
# gap: wide enough for the robot's footprint (0.36 m), too narrow for a path with clearance.
POCKET = """
name = "pocket"
[[rooms]]
name = "room"
type = "office"
min = [0.0, 0.0]
max = [6.0, 4.0]

[[furniture]]
name = "lower"
kind = "cabinet"
center = [0.75, 1.2]
size = [1.4, 0.4, 0.9]

[[furniture]]
name = "upper"
kind = "cabinet"
center = [0.75, 2.4]
size = [1.4, 0.4, 0.9]

[[furniture]]
name = "lower-jamb"
kind = "cabinet"
center = [1.65, 1.3]
size = [0.4, 0.6, 0.9]

[[furniture]]
name = "upper-jamb"
kind = "cabinet"
center = [1.65, 2.325]
size = [0.4, 0.55, 0.9]

[[furniture]]
name = "table"
kind = "dining table"
center = [5.0, 2.0]
size = [0.8, 0.8, 0.75]

[[objects]]
name = "cup"
class = "cup"
on = "table"
center = [5.0, 2.0]
size = [0.1, 0.1, 0.12]
shape = "cylinder"
"""


def in_pocket(x: float, y: float) -> bool:
    return x < 1.4 and 1.4 < y < 2.2


def test_the_clearance_field_is_the_exact_distance_to_the_obstacles(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, POCKET))
    space = free_space(scene, RADIUS)
    cap = RADIUS + PATH_CLEARANCE_M + 2 * space.resolution
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(space.free)
    for k in rng.choice(len(rows), size=200, replace=False):
        row, col = int(rows[k]), int(cols[k])
        exact = clearance(scene.obstacles(), *space.centre(row, col))
        assert abs(space.clearance[row, col] - min(exact, cap)) < 1e-9


def test_a_gap_narrower_than_robot_plus_clearance_cuts_the_path(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, POCKET))
    space = free_space(scene, RADIUS)
    wide = space.passable()
    # The robot's centre fits through the 0.45 m gap, a path 0.1 m wider does not.
    assert int(space.regions.max()) == 1
    assert int(wide.regions.max()) == 2
    assert wide.region_at(0.7, 1.8) != wide.region_at(4.0, 3.0)
    assert not (wide.free & ~space.free).any()  # a wide cell is a free cell
    assert np.all(space.clearance[wide.free] >= RADIUS + PATH_CLEARANCE_M)


def test_cells_in_the_pocket_are_not_leavable_for_a_target_outside(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, POCKET))
    space = free_space(scene, RADIUS)
    leavable = space.leavable(target_footprints(scene, "cup"), 1.0)
    rows, cols = np.nonzero(space.free)
    centres = [space.centre(int(r), int(c)) for r, c in zip(rows, cols, strict=True)]
    inside = np.array([in_pocket(x, y) for x, y in centres])
    assert inside.sum() > 100  # the pocket has room for the robot
    assert not leavable[rows[inside], cols[inside]].any()
    assert leavable[rows[~inside], cols[~inside]].mean() > 0.9
    # Beside a wall (footprint clear, but closer than the path's clearance) a start is
    # leavable: the robot turns away first.
    row, col = space.cell(3.0, 0.28)
    assert space.free[row, col] and leavable[row, col]
