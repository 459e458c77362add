"""Frontiers on hand-made grids, geodesic travel distances, and the map grown from depth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objnav.mapping.grid import FREE, OCCUPIED, UNKNOWN
from objnav.policy.exploration import (
    DepthMap,
    find_frontiers,
    free_side,
    frontier_cells,
    in_sight,
    known_window,
    travel_field,
    window_around,
)
from tests.objnav.policy.observations import map_grid, room


def test_frontier_cells_are_free_cells_beside_unknown_ones() -> None:
    free = np.zeros((5, 6), dtype=bool)
    occupied = np.zeros_like(free)
    free[1:4, 1:3] = True  # a free block; unknown to its right from column 3 on
    occupied[0, :] = occupied[4, :] = True
    occupied[:, 0] = True
    cells = frontier_cells(free, occupied)
    assert cells[1:4, 2].all()  # the column next to the unknown
    assert not cells[1:4, 1].any()  # wall on the left, free on the right: not a frontier
    assert not cells[occupied].any() and not cells[~free].any()


def test_frontiers_are_clustered_filtered_and_placed_on_themselves() -> None:
    cells = np.full((60, 100), UNKNOWN, dtype=np.int8)
    cells[10:50, 10:50] = FREE  # a 2 m x 2 m room, open (unknown) on every side
    cells[10:50, 9] = OCCUPIED  # ... but its west side is a wall
    cells[28:30, 70:73] = FREE  # a speck of 6 cells far off
    grid = map_grid(cells, 0.0, 0.0)
    frontiers = find_frontiers(grid, min_cells=8)
    assert len(frontiers) == 1  # the speck is too small, the room's three open sides join up
    frontier = frontiers[0]
    assert frontier.cells == 40 + 39 + 39  # east column and the north and south rows
    gx, gy = frontier.goal
    row, col = frontier.goal_cell
    assert grid.free_cells[row, col]
    assert math.isclose(gx, grid.origin + (col + 0.5) * grid.resolution)
    assert math.isclose(gy, grid.origin + (row + 0.5) * grid.resolution)
    # The centroid of a U open to the west lies inside it; the goal is the frontier cell nearest it.
    assert frontier.centroid[0] > 1.2
    assert len(find_frontiers(grid, min_cells=6)) == 2  # the speck counts when small ones do


def test_a_closed_room_has_no_frontier_and_an_open_door_has_one() -> None:
    closed = room(3.0, 2.0)
    assert find_frontiers(map_grid(closed, 0.0, 0.0)) == []
    opened = closed.copy()
    opened[15:25, -5:] = FREE  # a door in the east wall
    opened = np.pad(opened, ((0, 0), (0, 20)), constant_values=UNKNOWN)
    frontiers = find_frontiers(map_grid(opened, 0.0, 0.0))
    assert len(frontiers) == 1
    assert frontiers[0].goal[0] > 2.9  # in the doorway, on the room's east side
    assert 0.75 <= frontiers[0].goal[1] <= 1.25  # between the door's jambs


def test_travel_distances_go_round_walls() -> None:
    cells = room(4.0, 2.0)
    cells[:30, 38:42] = OCCUPIED  # a wall from the south, 0.5 m short of the north wall
    grid = map_grid(cells, 0.0, 0.0)
    window = known_window(grid)
    assert window is not None
    start, goal = (1.0, 0.6), (3.0, 0.6)
    field = travel_field(grid, (start[0], start[1]), window)
    straight = goal[0] - start[0]
    around = field.at(goal[0], goal[1])
    assert around > straight + 0.6  # up past the end of the wall and down again
    assert around < straight + 1.2
    assert field.at(start[0], start[1]) == 0.0
    # Inside the wall, and within the wall's margin with one: unreachable.
    assert math.isinf(field.at(2.0, 0.5))
    blocked = travel_field(grid, (start[0], start[1]), window, margin_m=0.3)
    assert math.isinf(blocked.at(goal[0], goal[1]))  # the 0.5 m gap closes
    assert math.isclose(field.nearest_within(goal[0], goal[1], 0.3),
                        around - 0.3, abs_tol=0.12)


def test_the_depth_map_marks_what_the_camera_looked_through() -> None:
    depth_map = DepthMap(robot_radius_m=0.18)
    wall = np.column_stack([np.full(201, 2.0), np.linspace(-1.0, 1.0, 201)])  # 2 m ahead
    depth_map.update(wall, 0.0, 0.0, 0.0, math.radians(30))
    rows, cols = depth_map.index(np.array([1.0, 2.0, 2.5, 0.5]), np.array([0.0, 0.0, 0.0, 1.5]))
    assert not depth_map.occupied_cells[rows[1], cols[1]]  # one frame's points: maybe stray
    depth_map.update(wall, 0.0, 0.0, 0.0, math.radians(30))
    free, occupied = depth_map.free_cells, depth_map.occupied_cells
    assert free[rows[0], cols[0]] and not occupied[rows[0], cols[0]]  # between robot and wall
    assert occupied[rows[1], cols[1]]  # the wall, grown by the radius
    assert not free[rows[2], cols[2]]  # behind the wall: not seen
    assert not free[rows[3], cols[3]]  # outside the field of view
    # Looking through where the wall was (it was noise, or the odometry drifted) clears it.
    for _ in range(4):
        depth_map.update(np.zeros((0, 2)), 0.0, 0.0, 0.0, math.radians(30))
    assert not depth_map.occupied_cells[rows[1], cols[1]]
    assert depth_map.free_cells[rows[1], cols[1]]


def test_where_the_robot_stands_is_free() -> None:
    depth_map = DepthMap(robot_radius_m=0.18)
    stray = np.array([[1.05, 0.0], [1.05, 0.0]])
    for _ in range(3):
        depth_map.update(stray, 0.0, 0.0, 0.0, math.radians(30))
    rows, cols = depth_map.index(np.array([1.0]), np.array([0.0]))
    assert depth_map.occupied_cells[rows[0], cols[0]]
    depth_map.visit(1.0, 0.0)  # the robot drove there: the points came from a drifted pose
    assert not depth_map.occupied_cells[rows[0], cols[0]]
    assert depth_map.free_cells[rows[0], cols[0]]


def test_a_frontier_opens_on_the_unseen_area_joined_to_it() -> None:
    # A 4 m x 3 m room, unknown all round beyond its walls: a doorway in the east wall onto
    # 2 m of unknown, and a gap 0.3 m x 0.5 m never seen (behind a chair) against the west wall.
    cells = room(4.0, 3.0)
    cells[25:35, -5:] = FREE
    cells[20:26, 5:15] = UNKNOWN
    grid = map_grid(np.pad(cells, 40, constant_values=UNKNOWN), -2.0, -2.0)
    frontiers = find_frontiers(grid, 6, gain_radius_m=2.5)
    doorway = next(f for f in frontiers if f.goal[0] > 3.5)
    gap = next(f for f in frontiers if f.goal[0] < 1.0)
    # The doorway: about half the disc of 2.5 m beyond it; the gap: its own 60 cells, not the
    # unknown beyond the west wall 0.25 m from it (not joined to it).
    assert 7.0 < doorway.gain_m2 < math.pi * 2.5 ** 2
    assert gap.gain_m2 == 60 * 0.05 ** 2
    assert all(f.gain_m2 == 0.0 for f in find_frontiers(grid, 6))  # not asked for


def test_a_line_of_sight_passes_the_grown_rim_but_not_an_obstacle() -> None:
    # Grown by 0.2 m: a wall 0.1 m thick is 0.5 m of occupied cells, from x 2.0 to 2.5.
    cells = np.full((40, 80), FREE, dtype=np.int8)
    cells[:30, 40:50] = OCCUPIED
    grid = map_grid(cells, 0.0, 0.0, inflated_m=0.2)
    assert not in_sight(grid, (1.0, 0.5), (3.5, 0.5), grown_m=0.2)  # through the wall
    assert in_sight(grid, (1.0, 1.45), (3.5, 1.45), grown_m=0.2)  # past its end, in the rim
    assert not in_sight(grid, (1.0, 1.45), (3.5, 1.45))  # the rim counts when not told
    assert in_sight(grid, (2.1, 1.0), (1.0, 1.0), skip_m=0.5)  # from inside the rim, outward


def test_an_object_on_a_shelf_against_a_wall_is_walked_up_to_from_where_it_was_seen() -> None:
    # A wall 0.1 m thick at x 2.0 with a shelf 0.3 m deep against its east side (x 2.1 to 2.4,
    # y 0.5 to 1.5): occupied from x 2.0 to 2.4 along the shelf. A book on the shelf.
    cells = np.full((40, 80), FREE, dtype=np.int8)
    cells[:, 40:42] = OCCUPIED
    cells[10:30, 42:48] = OCCUPIED
    grid = map_grid(cells, 0.0, 0.0, inflated_m=0.2)
    book = (2.25, 1.0)
    east = free_side(grid, book, (3.5, 1.0))
    west = free_side(grid, book, (0.5, 1.0))
    assert 2.4 <= east[0] <= 2.45 and east[1] == 1.0  # seen from the shelf's room
    assert 1.95 <= west[0] < 2.0 and west[1] == 1.0  # seen through the wall's other side
    assert free_side(grid, (3.0, 1.0), (3.5, 1.0)) == (3.0, 1.0)  # on free floor already
    # From the east room the walk to the free side it was seen from is the straight line; to
    # the west side it goes round the wall's end (the map knows nothing beyond y 0 and 2 m).
    walk = travel_field(grid, (3.5, 1.0), window_around(grid, (3.5, 1.0), 3.0))
    assert walk.at(*east) < 1.15 and walk.at(*west) > 2.5


def test_a_window_around_a_point_is_clipped_to_the_grid() -> None:
    grid = map_grid(np.full((40, 80), FREE, dtype=np.int8), 0.0, 0.0)
    r0, r1, c0, c1 = window_around(grid, (1.0, 1.0), 0.5)
    assert (r1 - r0, c1 - c0) == (21, 21)
    assert grid.origin + r0 * grid.resolution == pytest.approx(0.5)
    corner = grid.origin + 0.1
    assert window_around(grid, (corner, corner), 1.0)[::2] == (0, 0)
    far = grid.origin + grid.cells * grid.resolution - 0.1
    assert window_around(grid, (far, far), 1.0)[1::2] == (grid.cells, grid.cells)
