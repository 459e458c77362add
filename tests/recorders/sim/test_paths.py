"""The shortest path that SPL divides by: to a point from which success is possible."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.world.reachability import free_space, rasterise
from objnav.world.scene import load_scene
from objnav.world.starts import target_footprints
from recorders.sim.paths import shortest_path_length
from tests.recorders.sim.scenes import write

# Two rooms side by side, a door at the south end of the wall between them; the cup stands on
# a shelf in the east room 0.45 m from that wall.
TWO_ROOMS = """
name = "two"
[[rooms]]
name = "west"
type = "office"
min = [0.0, 0.0]
max = [3.0, 4.0]

[[rooms]]
name = "east"
type = "kitchen"
min = [3.0, 0.0]
max = [6.0, 4.0]

[[doors]]
name = "door"
center = [3.0, 0.6]
width = 0.9

[[furniture]]
name = "shelf"
kind = "shelf"
center = [3.45, 3.0]
size = [0.3, 0.6, 0.8]

[[objects]]
name = "cup"
class = "cup"
on = "shelf"
center = [3.45, 3.0]
size = [0.1, 0.1, 0.12]
shape = "cylinder"
color = [0.9, 0.1, 0.1]
"""


def test_points_behind_a_wall_are_no_goal_with_the_walls_given(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, TWO_ROOMS))
    space = free_space(scene, 0.18)
    targets = target_footprints(scene, "cup")
    walls = rasterise([w.rect for w in scene.walls()], space.origin, space.free.shape,
                      space.resolution)
    # In the west room, 0.8 m from the cup through the wall: within the radius, out of view.
    assert shortest_path_length(space, 2.6, 3.0, targets, 1.0) == 0.0
    through_door = shortest_path_length(space, 2.6, 3.0, targets, 1.0, walls)
    assert through_door > 3.5  # down to the door at y 0.6 and back up the east room
    # From the east room nothing changes.
    assert shortest_path_length(space, 5.0, 1.0, targets, 1.0, walls) == pytest.approx(
        shortest_path_length(space, 5.0, 1.0, targets, 1.0))
