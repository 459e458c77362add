"""Fast-marching paths: travel time from the goal over the obstacle grid (scikit-fmm), with speed
lowered near obstacles so that paths keep clear of them; the robot follows the steepest descent."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy import ndimage

from objnav.planning.grid import PlanningGrid


class PlanStatus(Enum):
    OK = "ok"
    UNREACHABLE = "unreachable"
    AT_GOAL = "at goal"


@dataclass(frozen=True)
class Plan:
    status: PlanStatus
    waypoint: tuple[float, float] | None = None
    cost: float = math.inf  # travel time at unit speed in the open (m)
    # The whole path from the start to the goal zone, by descent of the travel time.
    path: tuple[tuple[float, float], ...] = ()


class FastMarchingPlanner:
    def __init__(self, grid: PlanningGrid, robot_radius_m: float = 0.18, margin_m: float = 2.0,
                 lookahead_m: float = 0.5, clearance_m: float = 0.35,
                 max_projection_m: float = 1.0) -> None:
        self.grid = grid
        self.robot_radius_m = robot_radius_m
        self.margin_m = margin_m
        self.lookahead_m = lookahead_m
        self.clearance_m = clearance_m  # speed drops inside this distance of obstacles
        # A goal in blocked cells moves to the nearest reachable cell within this distance.
        self.max_projection_m = max_projection_m

    def _project(self, blocked: np.ndarray, near_start: np.ndarray,
                 to_goal: np.ndarray) -> tuple[int, int] | None:
        """The cell nearest the goal among those connected to the start, if near enough."""
        regions, _ = ndimage.label(~blocked)
        start_regions = np.unique(regions[near_start & ~blocked])
        reachable = np.isin(regions, start_regions[start_regions > 0])
        if not np.any(reachable):
            return None
        distance = np.where(reachable, to_goal, np.inf)
        cell = np.unravel_index(int(np.argmin(distance)), distance.shape)
        if distance[cell] > self.max_projection_m:
            return None
        return int(cell[0]), int(cell[1])

    def plan(self, start: tuple[float, float], goal: tuple[float, float],
             goal_radius_m: float) -> Plan:
        """The next waypoint toward ``goal``; the search window grows when a detour is needed."""
        plan = Plan(PlanStatus.UNREACHABLE)
        for margin in (self.margin_m, self.margin_m * 3):
            plan = self._plan(start, goal, goal_radius_m, margin)
            if plan.status is not PlanStatus.UNREACHABLE:
                break
        return plan

    def _plan(self, start: tuple[float, float], goal: tuple[float, float],
              goal_radius_m: float, margin: float) -> Plan:
        import skfmm

        grid = self.grid
        res = grid.resolution
        if math.hypot(goal[0] - start[0], goal[1] - start[1]) <= goal_radius_m:
            return Plan(PlanStatus.AT_GOAL, goal, 0.0, (start, goal))
        lo_x = min(start[0], goal[0]) - margin
        hi_x = max(start[0], goal[0]) + margin
        lo_y = min(start[1], goal[1]) - margin
        hi_y = max(start[1], goal[1]) + margin
        rows, cols = grid.index(np.array([lo_x, hi_x]), np.array([lo_y, hi_y]))
        r0, r1 = max(0, int(rows[0])), min(grid.cells, int(rows[1]) + 1)
        c0, c1 = max(0, int(cols[0])), min(grid.cells, int(cols[1]) + 1)
        occupied = grid.occupied((r0, r1, c0, c1))
        distance = ndimage.distance_transform_edt(~occupied) * res
        blocked = distance < max(res / 2, self.robot_radius_m - grid.inflated_m)
        ys = grid.origin + (np.arange(r0, r1) + 0.5) * res
        xs = grid.origin + (np.arange(c0, c1) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        near_start = np.hypot(gx - start[0], gy - start[1]) < self.robot_radius_m + res
        blocked &= ~near_start  # the robot is where it is, even if noise put a hit there
        to_goal = np.hypot(gx - goal[0], gy - goal[1])
        goal_zone = to_goal <= goal_radius_m
        if not np.any(goal_zone & ~blocked):
            # A goal on a table or against a wall: the nearest cell the robot can reach instead.
            projected = self._project(blocked, near_start, to_goal)
            if projected is None:
                return Plan(PlanStatus.UNREACHABLE)
            goal_zone = np.hypot(gx - gx[projected], gy - gy[projected]) <= res * 1.5
        phi = np.ma.MaskedArray(np.where(goal_zone, -1.0, 1.0), mask=blocked)
        speed = np.clip((distance + grid.inflated_m) / self.clearance_m, 0.05, 1.0)
        try:
            travel = skfmm.travel_time(phi, speed, dx=res)
        except ValueError:  # no zero contour: the goal zone is walled off
            return Plan(PlanStatus.UNREACHABLE)
        sr, sc = round((start[1] - ys[0]) / res), round((start[0] - xs[0]) / res)
        if np.ma.is_masked(travel[sr, sc]) or not np.isfinite(travel[sr, sc]):
            return Plan(PlanStatus.UNREACHABLE)
        here = float(travel[sr, sc])
        path = _descend(np.ma.filled(travel, np.inf), sr, sc, xs, ys)
        if here <= self.lookahead_m:  # the goal zone is within reach
            return Plan(PlanStatus.OK, goal, here, (*path, goal))
        reach = math.ceil(self.lookahead_m / res)
        window = travel[max(0, sr - reach):sr + reach + 1, max(0, sc - reach):sc + reach + 1]
        filled = np.ma.filled(window, np.inf)
        offsets = np.indices(filled.shape)
        dr = offsets[0] + max(0, sr - reach) - sr
        dc = offsets[1] + max(0, sc - reach) - sc
        filled[np.hypot(dr, dc) * res > self.lookahead_m] = np.inf
        best = np.unravel_index(int(np.argmin(filled)), filled.shape)
        if not np.isfinite(filled[best]) or filled[best] >= here:
            return Plan(PlanStatus.UNREACHABLE)
        br, bc = int(best[0] + max(0, sr - reach)), int(best[1] + max(0, sc - reach))
        return Plan(PlanStatus.OK, (float(xs[bc]), float(ys[br])), here, (*path, goal))


# The eight neighbours of a cell, as (row, column) offsets.
_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def _descend(travel: np.ndarray, row: int, col: int, xs: np.ndarray, ys: np.ndarray,
             max_steps: int = 4000) -> tuple[tuple[float, float], ...]:
    """Steepest descent over the travel-time field, cell to cell, down to its zero (the goal
    zone): the path the fast-marching solution describes."""
    rows, cols = travel.shape
    path = [(float(xs[col]), float(ys[row]))]
    for _ in range(max_steps):
        here = travel[row, col]
        if here <= 0:
            break
        best = (here, row, col)
        for dr, dc in _NEIGHBOURS:
            r, c = row + dr, col + dc
            if 0 <= r < rows and 0 <= c < cols and travel[r, c] < best[0]:
                best = (travel[r, c], r, c)
        if best[1:] == (row, col):
            break
        _, row, col = best
        path.append((float(xs[col]), float(ys[row])))
    return (*path[::4], path[-1]) if len(path) > 4 else tuple(path)
