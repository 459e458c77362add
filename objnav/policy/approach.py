"""Where the last metre starts (SearchRevision.SIDES_FIRST): once the target's position is known,
the side it is approached from is chosen on the map before the first try
(objnav.policy.navigation.SpotApproach drives there, and gives a side up for the next).

The spot is a free cell APPROACH_NEAR_M-APPROACH_FAR_M from the target, reachable from the
robot, with a line of sight to the target: the straight line from the spot to the target meets
no obstacle before the one the target stands on (what the line crosses, it enters once and does
not leave). Of those, the cheapest: its travel distance plus OCCLUDED_WEIGHT per metre of that
line inside the obstacle, so that the side where the target stands nearest the edge of its
table wins over the side across the table or behind the chair pushed up to it.

From SearchRevision.VIEW_AWARE (``Preference``) a spot also pays for lying farther from the target than
STAND_M and for standing nearer the grown obstacles than ROOM_M: on the SLAM map, 0.1-0.2 m off
the truth, the sides 0.9 m off at a table's corner or beside a chair drawn up to it had the robot
held by that corner 1.05-1.07 m from the cup (the success radius is 1 m) and given up, one after
the other, 20-30 s between sighting the cup and reaching it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from objnav.policy.exploration import FrontierGrid, travel_field

APPROACH_NEAR_M = 0.4
APPROACH_FAR_M = 0.9
# Cost (m of travel) per metre of the line of sight inside the target's own obstacle.
OCCLUDED_WEIGHT = 2.0
# The last part of the line, round the target's estimated position, is not read (the estimate
# is off by about this much; the target itself may be mapped as an obstacle).
TARGET_CORE_M = 0.15
# Spots within this distance of one tried are not chosen again.
TRIED_M = 0.4


# SearchRevision.VIEW_AWARE: a spot farther than STAND_M from the target costs NEAR_WEIGHT m of
# travel per metre beyond it (where the robot stops short of a spot, 0.2 m or so, it is still
# within the success radius); one nearer than ROOM_M to a grown obstacle costs ROOM_WEIGHT m
# per metre short of it (the map's error and an obstacle's corner out of the camera's view stop
# the robot there short of the spot).
STAND_M = 0.6
NEAR_WEIGHT = 4.0
ROOM_M = 0.2
ROOM_WEIGHT = 6.0


@dataclass(frozen=True)
class Preference:
    """What a spot pays beyond its travel and occlusion (SearchRevision.VIEW_AWARE)."""

    stand_m: float = STAND_M
    near_weight: float = NEAR_WEIGHT
    room_m: float = ROOM_M
    room_weight: float = ROOM_WEIGHT


@dataclass(frozen=True)
class Spot:
    x: float
    y: float
    cost: float  # travel (m) plus the occlusion charge


def line_of_sight(occupied: npt.NDArray[np.bool_], origin: float, resolution: float,
                  x0: npt.NDArray[np.float64], y0: npt.NDArray[np.float64],
                  target: tuple[float, float]) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """For each point (x0, y0): whether the line from it to ``target`` meets no obstacle but the
    one the target stands on (occupied samples of the line, outside TARGET_CORE_M of the target,
    form one run that reaches that core), and the length of that run (m). ``occupied`` is the
    whole grid's (row = y, column = x, cell (0, 0) at ``origin`` in x and y alike); cells off it
    count as free."""
    tx, ty = target
    step = resolution / 2
    length = np.hypot(tx - x0, ty - y0)
    count = max(2, math.ceil(float(length.max(initial=0.0)) / step) + 1)
    along = np.linspace(0.0, 1.0, count)[None, :]  # 0 at the point, 1 at the target
    sx = x0[:, None] + along * (tx - x0)[:, None]
    sy = y0[:, None] + along * (ty - y0)[:, None]
    rows = np.floor((sy - origin) / resolution).astype(np.intp)
    cols = np.floor((sx - origin) / resolution).astype(np.intp)
    cells = occupied.shape[0]
    inside = (rows >= 0) & (rows < cells) & (cols >= 0) & (cols < occupied.shape[1])
    hit = np.zeros(sx.shape, dtype=bool)
    hit[inside] = occupied[rows[inside], cols[inside]]
    read = (1.0 - along) * length[:, None] > TARGET_CORE_M  # outside the target's core
    hit &= read
    # Blocked: an occupied sample followed (nearer the target) by a free one that is read.
    seen_hit = np.maximum.accumulate(hit, axis=1)
    blocked = (seen_hit & ~hit & read).any(axis=1)
    spacing = length / (count - 1)
    return np.asarray(~blocked), np.asarray(hit.sum(axis=1) * spacing, dtype=np.float64)


def approach_spots(grid: FrontierGrid, start: tuple[float, float], target: tuple[float, float],
                   tried: list[tuple[float, float]], robot_radius_m: float,
                   clearance_m: float, prefer: Preference | None = None) -> list[Spot]:
    """Every observed free cell APPROACH_NEAR_M-APPROACH_FAR_M from ``target`` that the robot
    at ``start`` can reach, that sees the target and is more than TRIED_M from every spot in
    ``tried``, cheapest first (with ``prefer``, near ones with room round them cheaper)."""
    (sx, sy), (tx, ty) = start, target
    res, origin = grid.resolution, grid.origin
    reach = APPROACH_FAR_M + 0.5
    lo = np.floor((np.array([min(sx, tx), min(sy, ty)]) - reach - origin) / res).astype(int)
    hi = np.floor((np.array([max(sx, tx), max(sy, ty)]) + reach - origin) / res).astype(int)
    r0, r1 = max(0, int(lo[1])), min(grid.cells, int(hi[1]) + 1)
    c0, c1 = max(0, int(lo[0])), min(grid.cells, int(hi[0]) + 1)
    if r0 >= r1 or c0 >= c1:
        return []
    # Only the ring's cells are candidates: look them up first, march only if there are any.
    ring_r0 = max(r0, math.floor((ty - APPROACH_FAR_M - origin) / res))
    ring_r1 = min(r1, math.floor((ty + APPROACH_FAR_M - origin) / res) + 1)
    ring_c0 = max(c0, math.floor((tx - APPROACH_FAR_M - origin) / res))
    ring_c1 = min(c1, math.floor((tx + APPROACH_FAR_M - origin) / res) + 1)
    if ring_r0 >= ring_r1 or ring_c0 >= ring_c1:
        return []
    rows, cols = np.mgrid[ring_r0:ring_r1, ring_c0:ring_c1]
    xs = origin + (cols + 0.5) * res
    ys = origin + (rows + 0.5) * res
    apart = np.hypot(xs - tx, ys - ty)
    ok = grid.free_cells[rows, cols] & (apart >= APPROACH_NEAR_M) & (apart <= APPROACH_FAR_M)
    for px, py in tried:
        ok &= np.hypot(xs - px, ys - py) > TRIED_M
    if not ok.any():
        return []
    rows, cols, xs, ys = rows[ok], cols[ok], xs[ok], ys[ok]
    visible, occluded = line_of_sight(grid.occupied_cells, origin, res, xs, ys, target)
    if not visible.any():
        return []
    rows, cols, xs, ys, occluded = (rows[visible], cols[visible], xs[visible], ys[visible],
                                    occluded[visible])
    travel = travel_field(grid, start, (r0, r1, c0, c1), robot_radius_m + 0.05, clearance_m)
    distance = travel.distance[rows - r0, cols - c0]
    cost = distance + OCCLUDED_WEIGHT * occluded
    if prefer is not None:
        cost = cost + _preference(grid, (r0, r1, c0, c1), rows, cols, xs, ys, target, prefer)
    order = [k for k in np.lexsort((ys, xs, cost)) if math.isfinite(float(cost[k]))]
    return [Spot(float(xs[k]), float(ys[k]), float(cost[k])) for k in order]


def _preference(grid: FrontierGrid, window: tuple[int, int, int, int],
                rows: npt.NDArray[np.intp], cols: npt.NDArray[np.intp],
                xs: npt.NDArray[np.float64], ys: npt.NDArray[np.float64],
                target: tuple[float, float], prefer: Preference) -> npt.NDArray[np.float64]:
    """The charge (m) of each candidate (its whole-grid cell, its centre) for lying beyond
    ``prefer.stand_m`` of the target and within ``prefer.room_m`` of a grown obstacle."""
    r0, r1, c0, c1 = window
    res = grid.resolution
    beyond = np.maximum(0.0, np.hypot(xs - target[0], ys - target[1]) - prefer.stand_m)
    occupied = grid.occupied_cells[r0:r1, c0:c1]
    # Cells off the window count as free: what lies beyond it is more than room_m away.
    room = (ndimage.distance_transform_edt(~occupied) * res if occupied.any()
            else np.full(occupied.shape, math.inf))
    short = np.maximum(0.0, prefer.room_m - room[rows - r0, cols - c0])
    return np.asarray(prefer.near_weight * beyond + prefer.room_weight * short, dtype=np.float64)
