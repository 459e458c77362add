"""Observations and maps made on the spot for the policy tests."""

from __future__ import annotations

import math

import numpy as np

from objnav.mapping.grid import FREE, OCCUPIED, UNKNOWN, MapGrid
from objnav.messages import convert as c
from objnav.planning import PlanningGrid
from objnav.policy.base import Observation, Policy

K = c.Intrinsics.from_horizontal_fov(64, 48, math.pi / 3)
RESOLUTION = 0.05


def observe(t: float, x: float, y: float, yaw: float,
            seen: list[tuple[str, int, tuple[float, float]]] | None = None,
            grid: PlanningGrid | None = None, front: float = math.inf,
            depth: float = 2.0) -> Observation:
    """The robot at (x, y, yaw) at time t seeing ``seen`` (class, instance, floor position),
    every detection ``depth`` m ahead, with ``front`` m free straight ahead."""
    seen = seen or []
    detections = tuple(c.Detection(name, 1.0, (30.0, 22.0, 4.0, 4.0), str(i), (0.0, 0.0, depth), 50)
                       for name, i, _ in seen)
    profile = tuple((h, front if abs(h) < 0.05 else math.inf)
                    for h in np.linspace(-0.4, 0.4, 9).tolist())
    return Observation(int(t * 1e9), c.Odometry(int(t * 1e9), c.Pose.from_xy_yaw(x, y, yaw)),
                       detections, int(t * 1e9), front, K,
                       tuple(where for _, _, where in seen), profile, grid=grid)


def map_grid(cells: np.ndarray, x0: float, y0: float, inflated_m: float = 0.18) -> MapGrid:
    """A MapGrid from an array of FREE / OCCUPIED / UNKNOWN values whose cell (0, 0) has its
    corner at (x0, y0)."""
    grid = c.Grid(0, "map", RESOLUTION, c.Pose((x0, y0, 0.0)), cells.astype(np.int8))
    return MapGrid(grid, inflated_m)


def room(width_m: float, height_m: float, wall_m: float = 0.25, *,
         unknown_beyond: float | None = None) -> np.ndarray:
    """A free rectangle with occupied (grown) walls round it, its corner at the array's (0, 0);
    with ``unknown_beyond`` the cells beyond that x (m) are unknown."""
    rows, cols = round(height_m / RESOLUTION), round(width_m / RESOLUTION)
    cells = np.full((rows, cols), FREE, dtype=np.int8)
    w = round(wall_m / RESOLUTION)
    cells[:w, :] = OCCUPIED
    cells[-w:, :] = OCCUPIED
    cells[:, :w] = OCCUPIED
    cells[:, -w:] = OCCUPIED
    if unknown_beyond is not None:
        cells[:, round(unknown_beyond / RESOLUTION):] = UNKNOWN
    return cells


def ahead(grid: MapGrid, x: float, y: float, yaw: float, radius_m: float = 0.18) -> float:
    """Free depth straight ahead of the robot: to the first grown obstacle cell, plus the growth."""
    for step in range(1, 200):
        d = step * RESOLUTION / 2
        row, col = grid.index(np.array([x + d * math.cos(yaw)]), np.array([y + d * math.sin(yaw)]))
        if grid.occupied_cells[int(row[0]), int(col[0])]:
            return d + radius_m
    return math.inf


def drive(policy: Policy, grid: MapGrid, x: float, y: float, yaw: float, seconds: float,
          dt: float = 0.1) -> list[tuple[float, float, float, c.Decision | None]]:
    """A kinematic closed loop on ``grid``: the policy's commands integrated for ``seconds``;
    (x, y, yaw, decision) per step."""
    steps = []
    for k in range(round(seconds / dt)):
        action = policy.act(observe(k * dt, x, y, yaw, grid=grid,
                                    front=ahead(grid, x, y, yaw)))
        v, w = action.velocity.linear, action.velocity.angular
        steps.append((x, y, yaw, action.decision))
        yaw = math.remainder(yaw + w * dt, 2 * math.pi)
        x, y = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw)
    return steps
