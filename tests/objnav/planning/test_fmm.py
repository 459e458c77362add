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
