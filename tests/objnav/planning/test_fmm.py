from __future__ import annotations

import itertools
import math

import numpy as np

from objnav.planning import FastMarchingPlanner, ObstacleGrid, PlanStatus


def wall_with_door(grid: ObstacleGrid) -> None:
    """A wall along x = 0 from y = -9 to 9 with a 0.9 m opening at y = 1.5."""
    ys = np.arange(-9.0, 9.0, 0.02)
    ys = ys[np.abs(ys - 1.5) > 0.45]
    points = np.column_stack([np.zeros_like(ys), ys])
    grid.add(points)
    grid.add(points)  # two hits make a cell occupied


def test_path_goes_through_the_door() -> None:
    grid = ObstacleGrid()
    wall_with_door(grid)
    planner = FastMarchingPlanner(grid)
    x, y = -1.5, -1.0
    path = [(x, y)]
    for _ in range(60):
        plan = planner.plan((x, y), (1.5, -1.0), 0.3)
        if plan.status is PlanStatus.AT_GOAL:
            break
        assert plan.status is PlanStatus.OK and plan.waypoint is not None
        x, y = plan.waypoint
        path.append((x, y))
        if (x, y) == (1.5, -1.0):
            break
    assert (x, y) == (1.5, -1.0)
    crossings = [a[1] + (b[1] - a[1]) * (0 - a[0]) / (b[0] - a[0])
                 for a, b in itertools.pairwise(path) if a[0] < 0 <= b[0]]
    assert len(crossings) == 1 and abs(crossings[0] - 1.5) < 0.45  # through the opening


def test_walled_off_goal_is_a_status() -> None:
    grid = ObstacleGrid()
    angles = np.linspace(0, 2 * math.pi, 400)
    ring = np.column_stack([2 + np.cos(angles), np.sin(angles)])
    grid.add(ring)
    grid.add(ring)
    plan = FastMarchingPlanner(grid).plan((-2.0, 0.0), (2.0, 0.0), 0.2)
    assert plan.status is PlanStatus.UNREACHABLE


def test_the_path_descends_the_travel_time_through_the_door_clear_of_the_wall() -> None:
    grid = ObstacleGrid()
    wall_with_door(grid)
    plan = FastMarchingPlanner(grid, robot_radius_m=0.18).plan((-1.5, -1.0), (1.5, -1.0), 0.3)
    assert plan.status is PlanStatus.OK and len(plan.path) > 10
    assert math.dist(plan.path[0], (-1.5, -1.0)) < 0.05 and plan.path[-1] == (1.5, -1.0)
    crossing = [a for a, b in itertools.pairwise(plan.path) if a[0] < 0 <= b[0]]
    assert len(crossing) == 1 and abs(crossing[0][1] - 1.5) < 0.45  # in the opening
    # Every step of the path keeps the robot's radius from the wall cells.
    wall_y = np.abs(np.array([p[1] for p in plan.path]) - 1.5) > 0.45
    near_wall = np.abs(np.array([p[0] for p in plan.path]))[wall_y]
    assert near_wall.min() > 0.18
    steps = [math.dist(a, b) for a, b in itertools.pairwise(plan.path)]
    assert max(steps) < 0.35  # a continuous path (a vertex every 4 cells), not jumps


def test_a_goal_on_a_table_is_projected_to_the_nearest_reachable_cell() -> None:
    grid = ObstacleGrid()
    xs, ys = np.meshgrid(np.arange(1.0, 2.0, 0.02), np.arange(-0.4, 0.4, 0.02))
    table = np.column_stack([xs.ravel(), ys.ravel()])
    grid.add(table)
    grid.add(table)
    plan = FastMarchingPlanner(grid, robot_radius_m=0.18).plan((-1.0, 0.0), (1.5, 0.0), 0.3)
    assert plan.status is PlanStatus.OK
    end = plan.path[-2]  # the last cell of the descent, before the goal itself
    # Beside the table's long side, the nearest place clear of it by the robot's radius.
    assert 1.0 < end[0] < 2.0 and 0.58 < abs(end[1]) < 0.7
    assert math.dist(end, (1.5, 0.0)) < 0.7
    # Too deep inside an obstacle to stand in for it: unreachable.
    far = FastMarchingPlanner(grid, robot_radius_m=0.18, max_projection_m=0.3)
    assert far.plan((-1.0, 0.0), (1.5, 0.0), 0.3).status is PlanStatus.UNREACHABLE
