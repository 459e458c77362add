"""Traversal Search, the paper's exhaustive baseline: follow the walls of every room, keeping them
on the right, until the target is seen; then approach it as the decision node does.

The wall is followed on the map: the distance from the robot's centre to the nearest obstacle
(the map's cells, grown by the robot's radius) and its gradient give the direction along the
wall (the gradient turned clockwise, so the wall stays on the right) and the correction that
holds the robot WALL_M off it. Concave corners turn the robot left, the ends of walls (door
jambs) turn it right round them into the next room, so one circuit of the free space's outer
boundary passes along every room. A short closed circuit is a free-standing piece of furniture:
the robot leaves it straight away and follows the next wall it meets.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from enum import Enum

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from objnav.messages.convert import Decision, DecisionMode, Pose, Velocity
from objnav.planning import PlanningGrid
from objnav.policy.base import Action, DecisionCount, Observation, PolicyConfig
from objnav.policy.memory import ObjectMemory
from objnav.policy.navigation import Navigator, TargetRule, window_around, wrap

# Centre of the robot to the grown obstacle: below half the grown width of a door (0.27 m for
# 0.9 m doors and a 0.18 m robot), so that in a doorway the jamb on the right stays the nearest.
WALL_M = 0.27
SEARCH_M = 1.2  # no obstacle this close: drive on until one is
WINDOW_M = 2.0  # the distance field is computed this far round the robot
GAIN = 4.0  # heading correction per metre off WALL_M
PROBE_M = 0.1  # the gradient is measured over this step
# The followed wall is the obstacle through the cell nearest to where it was last read, when that
# cell is this close to it.
SNAP_M = 0.3
LOOK_AHEAD_M = 0.2
# A circuit that closes within LOOP_CLOSE_M of where it began after less than ISLAND_M is round
# a free-standing obstacle.
LOOP_CLOSE_M = 0.4
LOOP_MIN_M = 3.0
ISLAND_M = 10.0
LEAVE_MAX_M = 4.0
RECENT_NS = 10_000_000_000  # depth points older than this no longer count as walls
# Less free depth than this straight ahead: a wall in front, turn left (it goes on the right).
FRONT_M = 0.55


class WallGrid:
    """What the wall is read from: the depth points of the last RECENT_NS (grown by the robot's
    radius), and the brain's map when it gives one. Recent points only: the wheel odometry
    drifts, and a wall seen a minute ago would be off by then; the map misses stretches of wall
    seen only at grazing angles, which a frame's points do not."""

    def __init__(self, robot_radius_m: float, resolution: float = 0.05, size_m: float = 40.0) -> None:
        self.resolution = resolution
        self.cells = round(size_m / resolution)
        self.origin = -size_m / 2.0
        self.inflated_m = robot_radius_m
        self.map: PlanningGrid | None = None
        self._frames: deque[tuple[int, npt.NDArray[np.float64]]] = deque()

    def add(self, stamp_ns: int, points: npt.NDArray[np.float64]) -> None:
        self._frames.append((stamp_ns, points))
        while self._frames and self._frames[0][0] < stamp_ns - RECENT_NS:
            self._frames.popleft()

    def index(self, x: npt.NDArray[np.float64],
              y: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        col = np.floor((x - self.origin) / self.resolution).astype(np.intp)
        row = np.floor((y - self.origin) / self.resolution).astype(np.intp)
        return row, col

    def occupied(self, window: tuple[int, int, int, int]) -> npt.NDArray[np.bool_]:
        r0, r1, c0, c1 = window
        pad = math.ceil(self.inflated_m / self.resolution) + 1
        p0, q0 = r0 - pad, c0 - pad
        hits = np.zeros((r1 - r0 + 2 * pad, c1 - c0 + 2 * pad), dtype=np.int32)
        for _, points in self._frames:
            if points.size == 0:
                continue
            rows, cols = self.index(points[:, 0], points[:, 1])
            rows, cols = rows - p0, cols - q0
            inside = (rows >= 0) & (rows < hits.shape[0]) & (cols >= 0) & (cols < hits.shape[1])
            np.add.at(hits, (rows[inside], cols[inside]), 1)
        solid = hits >= 2
        grown = (ndimage.distance_transform_edt(~solid) * self.resolution < self.inflated_m
                 if solid.any() else solid)
        occupied = grown[pad:pad + r1 - r0, pad:pad + c1 - c0]
        grid = self.map
        if grid is not None and (grid.resolution, grid.cells, grid.origin) == (
                self.resolution, self.cells, self.origin):
            occupied = occupied | grid.occupied(window)
        return np.asarray(occupied)


class _Mode(Enum):
    SEEK = "seek"
    FOLLOW = "follow"
    LEAVE = "leave"
    TARGET = "target"


@dataclass(frozen=True)
class WallReading:
    distance: float  # from the point to the wall, grown by the robot's radius (m)
    gx: float  # unit gradient, pointing away from the wall; zero when no wall is near
    gy: float
    wall: tuple[float, float] | None  # the wall's cell nearest the point: where to read it next


def wall_field(grid: PlanningGrid, x: float, y: float, robot_radius_m: float,
               follow: tuple[float, float] | None = None, window_m: float = WINDOW_M) -> WallReading:
    """The wall near (x, y): with ``follow``, the obstacle (eight-connected occupied cells)
    through the cell nearest that point — the wall being followed, so that the other jamb of a
    door does not take over from it — else the nearest obstacle of all. Distance is
    ``window_m`` where nothing is that close."""
    none = WallReading(window_m, 0.0, 0.0, None)
    window = window_around(grid, x, y, window_m)
    if window is None:
        return none
    r0, _, c0, _ = window
    occupied = grid.occupied(window)
    if not occupied.any():
        return none
    res = grid.resolution

    def cell(px: float, py: float) -> tuple[float, float]:
        return (py - grid.origin) / res - 0.5 - r0, (px - grid.origin) / res - 0.5 - c0

    wall = occupied
    if follow is not None:
        fr, fc = cell(*follow)
        fr_i, fc_i = round(fr), round(fc)
        if 0 <= fr_i < occupied.shape[0] and 0 <= fc_i < occupied.shape[1]:
            apart, (nr, nc) = ndimage.distance_transform_edt(~occupied, return_indices=True)
            if apart[fr_i, fc_i] * res <= SNAP_M:
                labels, _ = ndimage.label(occupied, structure=np.ones((3, 3), dtype=bool))
                wall = labels == labels[nr[fr_i, fc_i], nc[fr_i, fc_i]]
    raw, (wr, wc) = ndimage.distance_transform_edt(~wall, return_indices=True)
    # To the edge of the nearest cell, not its centre; grown the rest of the robot's radius.
    distance = raw * res - res / 2 - max(0.0, robot_radius_m - grid.inflated_m)

    def at(px: float, py: float) -> float:
        row, col = cell(px, py)
        return float(ndimage.map_coordinates(distance, [[row], [col]], order=1, mode="nearest")[0])

    here = at(x, y)
    gx = (at(x + PROBE_M, y) - at(x - PROBE_M, y)) / (2 * PROBE_M)
    gy = (at(x, y + PROBE_M) - at(x, y - PROBE_M)) / (2 * PROBE_M)
    norm = math.hypot(gx, gy)
    row, col = cell(x, y)
    row_i = min(max(round(row), 0), wall.shape[0] - 1)
    col_i = min(max(round(col), 0), wall.shape[1] - 1)
    nearest = (grid.origin + (int(wc[row_i, col_i]) + c0 + 0.5) * res,
               grid.origin + (int(wr[row_i, col_i]) + r0 + 0.5) * res)
    if norm < 1e-6 or here >= window_m:
        return WallReading(min(here, window_m), 0.0, 0.0, nearest if here < window_m else None)
    return WallReading(here, gx / norm, gy / norm, nearest)


def follow_heading(distance: float, gx: float, gy: float) -> float:
    """The heading (rad, map frame) that runs along the wall with it on the right, steered back
    toward WALL_M off it."""
    tx, ty = gy, -gx  # the gradient turned clockwise
    correction = max(-0.8, min(0.8, GAIN * (distance - WALL_M)))
    return math.atan2(ty - correction * gy, tx - correction * gx)


def ahead_clearance(observation: Observation, half_width_rad: float = 0.05) -> float:
    """Free depth (m) straight ahead: the least over the profile's headings near the axis."""
    near = [d for h, d in observation.clearance_profile if abs(h) <= half_width_rad]
    return min(near) if near else observation.front_clearance_m


def drive(bearing: float, observation: Observation, config: PolicyConfig) -> Velocity:
    """Toward ``bearing`` (rad, left positive), turning on the spot while it is far off the
    heading; a wall in front turns the robot left."""
    if ahead_clearance(observation) < FRONT_M:
        return Velocity(0.0, config.max_angular_rps * 0.5)
    angular = max(-config.max_angular_rps, min(config.max_angular_rps, 2.0 * bearing))
    linear = config.max_linear_mps * max(0.0, 1.0 - abs(bearing) / 0.5)
    return Velocity(linear, angular)


class TraversalSearch:
    def __init__(self, config: PolicyConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng  # unused: the traversal is deterministic; kept for the common signature
        self._navigator = Navigator(config)
        self._memory = ObjectMemory()
        self._target = TargetRule(config, self._navigator)
        self._mode: _Mode | None = None
        self._decisions = DecisionCount()
        self._anchor: tuple[float, float] | None = None  # where following this wall began
        self._followed_m = 0.0
        self._leave_heading = 0.0
        self._left_m = 0.0
        self._last_xy: tuple[float, float] | None = None
        self._wall: tuple[float, float] | None = None  # where the followed wall was last read
        self._walls = WallGrid(config.robot_radius_m)

    @property
    def name(self) -> str:
        return "traversal"

    def _decide(self, observation: Observation, mode: DecisionMode, reason: str,
                chosen: str = "", instance: int = -1,
                goal: tuple[float, float] | None = None) -> Decision:
        decision = Decision(
            stamp_ns=observation.stamp_ns, sequence=self._decisions.take(), mode=mode,
            strategy=self.name, target=self.config.target, chosen_class=chosen,
            chosen_instance=instance, chosen_score=1.0 if chosen else 0.0,
            goal=Pose.from_xy_yaw(goal[0], goal[1], 0.0) if goal else None,
            reason=reason, frame_id=observation.odom.frame_id)
        return decision

    def act(self, observation: Observation) -> Action:
        self._navigator.observe(observation)
        self._memory.remember(observation)
        if observation.obstacles is not None:
            self._walls.add(observation.stamp_ns, observation.obstacles)
        self._walls.map = observation.grid
        x, y = observation.odom.pose.position[:2]
        step = math.hypot(x - self._last_xy[0], y - self._last_xy[1]) if self._last_xy else 0.0
        self._last_xy = (x, y)
        decision = None
        found = self._target.act(observation, self._memory)
        if found is not None:
            if found.reason is not None:
                self._mode = _Mode.TARGET
            if found.reason is not None or found.note is not None:
                remembered = self._memory.nearest(self.config.target, x, y)
                decision = self._decide(observation, DecisionMode.APPROACH_TARGET, found.summary,
                                        self.config.target, found.instance_id,
                                        (remembered.x, remembered.y) if remembered else None)
            velocity = found.velocity
        else:
            velocity, decision = self._traverse(observation, step)
        # Backing off, turn away from the wall on the right.
        velocity = self._navigator.unstick(observation, velocity, turn=0.8)
        return Action(velocity, decision, self._navigator.path)

    def _switch(self, observation: Observation, mode: _Mode, reason: str) -> Decision:
        self._mode = mode
        return self._decide(observation, DecisionMode.FOLLOW_WALL, reason)

    def _traverse(self, observation: Observation, step: float) -> tuple[Velocity, Decision | None]:
        x, y = observation.odom.pose.position[:2]
        yaw = observation.odom.pose.yaw
        blocked = ahead_clearance(observation) < FRONT_M
        # The wall is read a little ahead, so that a wall in front turns the robot before it
        # blocks it (and the end of a wall turns it round while it still has room). Something
        # in the way becomes the wall to follow.
        follow = self._wall if self._mode is _Mode.FOLLOW and not blocked else None
        reading = wall_field(self._walls, x + LOOK_AHEAD_M * math.cos(yaw),
                             y + LOOK_AHEAD_M * math.sin(yaw), self.config.robot_radius_m, follow)
        decision = None
        if self._mode is _Mode.LEAVE:
            self._left_m += step
            if self._left_m < LEAVE_MAX_M and not (blocked and self._left_m > 0.5):
                bearing = wrap(self._leave_heading - yaw)
                return drive(bearing, observation, self.config), None
            self._mode = None
        if reading.distance >= SEARCH_M or (reading.gx == 0.0 and reading.gy == 0.0):
            self._wall = None
            if self._mode is not _Mode.SEEK:
                decision = self._switch(observation, _Mode.SEEK,
                                        f"no wall within {SEARCH_M:.1f} m: driving on to one")
            return drive(0.0, observation, self.config), decision
        self._wall = reading.wall
        if self._mode is not _Mode.FOLLOW:
            decision = self._switch(observation, _Mode.FOLLOW,
                                    f"wall {reading.distance + self.config.robot_radius_m:.2f} m "
                                    "away: following it on the right")
            self._anchor, self._followed_m = (x, y), 0.0
        self._followed_m += step
        assert self._anchor is not None
        if self._followed_m > LOOP_MIN_M and math.hypot(x - self._anchor[0],
                                                        y - self._anchor[1]) < LOOP_CLOSE_M:
            if self._followed_m < ISLAND_M:
                self._leave_heading = math.atan2(reading.gy, reading.gx)
                self._left_m, self._wall = 0.0, None
                decision = self._switch(observation, _Mode.LEAVE,
                                        f"circuit of {self._followed_m:.1f} m closed round a "
                                        "free-standing obstacle: leaving it")
                return drive(wrap(self._leave_heading - yaw), observation, self.config), decision
            decision = self._decide(observation, DecisionMode.FOLLOW_WALL,
                                    f"circuit of {self._followed_m:.1f} m closed: going round again")
            self._anchor, self._followed_m = (x, y), 0.0
        heading = follow_heading(reading.distance, reading.gx, reading.gy)
        return drive(wrap(heading - yaw), observation, self.config), decision


__all__ = ["TraversalSearch", "follow_heading", "wall_field"]
