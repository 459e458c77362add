"""Getting somewhere on purpose, shared by the strategies that do: fast-marching paths over the
map (or over obstacles grown from depth when the brain does not map), steering round what is in
view, backing off when forward commands do not move the robot, and the target rule — the target
in view or remembered is approached, as by the paper's decision node."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from objnav.mapping.grid import MapGrid
from objnav.messages.convert import Velocity
from objnav.planning import FastMarchingPlanner, PlanningGrid, PlanStatus
from objnav.policy.base import Observation, PolicyConfig, approach, best_of_class, steer
from objnav.policy.exploration import DepthMap, FrontierGrid, travel_field
from objnav.policy.memory import ObjectMemory

REPLAN_NS = 500_000_000
BLOCKED_NS = 2_000_000_000
BACK_OFF_NS = 1_000_000_000
BACK_OFF_TURN = 0.5  # rad/s while backing off
# A remembered target closer than this, yet not in view: turn round to find it.
TARGET_HERE_M = 1.0
# The target in view nearer than this (depth): steer straight at it.
APPROACH_M = 0.7
# A plan this short (m) has the robot in its goal zone (or at the cell nearest the goal).
AT_ZONE_M = 0.15
# The target in view nearer than this (depth) is approached by sight when the map offers no
# nearer cell or only a detour.
CREEP_M = 1.6
CREEP_NS = 20_000_000_000
# Not moved for this long, whatever the commands (turning to and fro in a doorway): back off.
WEDGED_NS = 10_000_000_000
# Paths keep at least this much further from obstacles than the robot's radius; beyond it the
# planner's speed field keeps them in the middle of what is free (a door 0.9 m wide leaves a
# robot of 0.18 m radius 0.27 m on either side, which a map grown from drifting odometry
# narrows further).
CLEARANCE_M = 0.02


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def bearing_to(observation: Observation, x: float, y: float) -> float:
    """Angle (rad, left positive) from the robot's heading to the point (x, y)."""
    ox, oy = observation.odom.pose.position[:2]
    return wrap(math.atan2(y - oy, x - ox) - observation.odom.pose.yaw)


def distance_to(observation: Observation, x: float, y: float) -> float:
    ox, oy = observation.odom.pose.position[:2]
    return math.hypot(x - ox, y - oy)


def half_fov(observation: Observation) -> float:
    """Half the camera's horizontal field of view (rad); 30 degrees before camera info."""
    k = observation.intrinsics
    return math.atan2(k.width / 2, k.fx) if k is not None else math.radians(30.0)


class Navigator:
    """Drives to points along planned paths over the brain's map or, without one, over a map
    grown from depth (``depth_map``); ``observe`` first at every step."""

    def __init__(self, config: PolicyConfig) -> None:
        self.config = config
        self.depth_map = DepthMap(config.robot_radius_m)
        self.planner = FastMarchingPlanner(self.depth_map, config.robot_radius_m + CLEARANCE_M,
                                           clearance_m=0.6)
        self.status = PlanStatus.OK  # of the latest plan
        self.cost = math.inf  # of the latest plan: its travel (m) to the goal zone
        self.path: tuple[tuple[float, float], ...] | None = None  # planned at this step
        self._waypoint: tuple[float, float] | None = None
        self._planned_at = 0
        self._planned_for: tuple[float, float] | None = None
        self._moving_since: tuple[int, float, float] | None = None
        self._backing_until: int | None = None
        self._back_offs = 0
        self._still_since: tuple[int, float, float] | None = None

    def observe(self, observation: Observation) -> None:
        self.path = None
        if observation.grid is not None:
            self.planner.grid = observation.grid
        else:
            (x, y, _), yaw = observation.odom.pose.position, observation.odom.pose.yaw
            if observation.obstacles is not None:
                self.depth_map.update(observation.obstacles, x, y, yaw, half_fov(observation))
            # Where the robot drove is free, whatever points from drifted poses say.
            self.depth_map.visit(x, y)

    @property
    def grid(self) -> PlanningGrid:
        """The grid planned on: the brain's map when it gives one, else the depth map."""
        return self.planner.grid

    def drive_to(self, observation: Observation, x: float, y: float, radius_m: float) -> Velocity:
        """Toward (x, y) along the fast-marching path (replanned every REPLAN_NS, when the goal
        changes or the waypoint is reached); straight at it when no path is known."""
        ox, oy = observation.odom.pose.position[:2]
        due = (self._waypoint is None or observation.stamp_ns - self._planned_at >= REPLAN_NS
               or math.hypot(self._waypoint[0] - ox, self._waypoint[1] - oy) < 0.2
               or self._planned_for != (x, y))
        if due:
            plan = self.planner.plan((ox, oy), (x, y), radius_m)
            self.status, self.cost = plan.status, plan.cost
            reachable = plan.status is not PlanStatus.UNREACHABLE
            self._waypoint = plan.waypoint if reachable else (x, y)
            self.path = plan.path if reachable else None
            self._planned_at, self._planned_for = observation.stamp_ns, (x, y)
        wx, wy = self._waypoint if self._waypoint is not None else (x, y)
        return steer(bearing_to(observation, wx, wy), distance_to(observation, x, y), observation,
                     self.config)

    def unstick(self, observation: Observation, velocity: Velocity,
                turn: float | None = None) -> Velocity:
        """Back off when forward commands have not moved the robot for a while (a door jamb
        or table corner beside the robot, out of the camera's view) or any commands for longer
        (turning to and fro in a doorway), turning at ``turn`` rad/s or, by default, to either
        side in turn (which side the obstacle is on is not known)."""
        x, y = observation.odom.pose.position[:2]
        if turn is None:
            turn = BACK_OFF_TURN if self._back_offs % 2 else -BACK_OFF_TURN
        if self._backing_until is not None:
            if observation.stamp_ns < self._backing_until:
                return Velocity(-0.15, turn)
            self._backing_until = None
            self._waypoint = None  # replan from where the robot ended up
        self._still_since, wedged = _stalled(self._still_since, observation.stamp_ns, x, y,
                                             WEDGED_NS)
        if wedged:
            return self._back_off(observation.stamp_ns, turn)
        if velocity.linear <= 0:
            self._moving_since = None
            return velocity
        self._moving_since, blocked = _stalled(self._moving_since, observation.stamp_ns, x, y,
                                               BLOCKED_NS)
        if blocked:
            return self._back_off(observation.stamp_ns, turn)
        return velocity

    def _back_off(self, stamp_ns: int, turn: float) -> Velocity:
        self._backing_until = stamp_ns + BACK_OFF_NS
        self._back_offs += 1
        return Velocity(-0.15, turn)

    @property
    def backing_off(self) -> bool:
        return self._backing_until is not None


def _stalled(mark: tuple[int, float, float] | None, stamp_ns: int, x: float, y: float,
             limit_ns: int) -> tuple[tuple[int, float, float] | None, bool]:
    """The robot at (x, y): the new mark of where it last moved from (time, x, y), and whether
    it has not moved 5 cm from there for ``limit_ns`` (the mark is then cleared)."""
    if mark is None or math.hypot(x - mark[1], y - mark[2]) > 0.05:
        return (stamp_ns, x, y), False
    if stamp_ns - mark[0] > limit_ns:
        return None, True
    return mark, False


@dataclass(frozen=True)
class TargetStep:
    velocity: Velocity
    instance_id: int
    # Set on the step the rule takes over (the strategy publishes a decision then).
    reason: str | None = None


class TargetRule:
    """The target in view → go to it (along the planned path to the reachable cell nearest it
    while it is more than APPROACH_M away, straight at it then); seen before and out of view now
    → keep going to where it was seen; there and still not in view → turn round to find it.

    The path leads round what stands beside the target (the chair at the table): steering
    straight at a target a metre off often leaves the robot pressed against such a thing just
    outside the success radius. But when the target is within CREEP_M and the map offers no
    nearer cell, or only one round a detour (a map grown from depth closes the gap between a
    desk and its chair, and the detour leads out of the room), the last metre is driven by what
    the camera sees, for at most CREEP_NS at a time."""

    def __init__(self, config: PolicyConfig, navigator: Navigator, arrive_m: float = 0.5) -> None:
        self.config = config
        self.navigator = navigator
        self.arrive_m = arrive_m
        self.engaged = False
        self._creep_since: int | None = None
        self._no_creep_until = 0
        self._side = _SideApproach()

    @property
    def creeping(self) -> bool:
        return self._creep_since is not None

    def _near_but_not_on_the_map(self, observation: Observation, distance: float,
                                 target_at: tuple[float, float] | None) -> bool:
        """The target is ``distance`` away and the latest plan to it ends where the robot is,
        or makes a detour: creep by sight (from now, unless a creep just timed out)."""
        if self._creep_since is not None:
            if observation.stamp_ns - self._creep_since <= CREEP_NS:
                return True
            self._creep_since = None  # it did not get there: from another side, if any
            if target_at is None or not self._side.start(observation, self.navigator, target_at):
                self._no_creep_until = observation.stamp_ns + 2 * CREEP_NS
        if observation.stamp_ns < self._no_creep_until or distance >= CREEP_M:
            return False
        navigator = self.navigator
        if navigator.status is PlanStatus.UNREACHABLE or not (
                navigator.cost < AT_ZONE_M or navigator.cost > 2 * distance + 1.0):
            return False
        self._creep_since = observation.stamp_ns
        return True

    def act(self, observation: Observation, memory: ObjectMemory) -> TargetStep | None:
        """The step toward the target, or None while it has never been seen."""
        config = self.config
        target = best_of_class(observation.detections, config.target)
        ox, oy = observation.odom.pose.position[:2]
        remembered = memory.nearest(config.target, ox, oy)
        if target is None and remembered is None:
            return None
        reason = None
        if not self.engaged:
            self.engaged = True
            reason = "target in view" if target is not None else "target remembered"
        if target is not None:
            instance = int(target.instance_id) if target.instance_id.isdigit() else -1
            depth = target.position[2] if target.position is not None else math.inf
            far = depth > APPROACH_M
            side = self._side.step(observation, self.navigator)
            if side is not None:
                return TargetStep(side, instance, reason)
            at = (remembered.x, remembered.y) if remembered is not None else None
            if remembered is not None and far and not self._near_but_not_on_the_map(
                    observation, depth, at):
                velocity = self.navigator.drive_to(observation, remembered.x, remembered.y,
                                                   self.arrive_m)
            else:
                velocity = approach(target, observation, config)
            return TargetStep(velocity, instance, reason)
        assert remembered is not None
        side = self._side.step(observation, self.navigator)
        if side is not None:
            return TargetStep(side, remembered.instance_id, reason)
        distance = distance_to(observation, remembered.x, remembered.y)
        if distance < TARGET_HERE_M or self._near_but_not_on_the_map(
                observation, distance, (remembered.x, remembered.y)):
            bearing = bearing_to(observation, remembered.x, remembered.y)
            turn = bearing if abs(bearing) > 0.15 else 1.0  # faced it and it is not there: look
            velocity = Velocity(0.0, math.copysign(config.max_angular_rps * 0.6, turn))
        else:
            velocity = self.navigator.drive_to(observation, remembered.x, remembered.y,
                                               self.arrive_m)
        return TargetStep(velocity, remembered.instance_id, reason)


@dataclass
class _SideApproach:
    """After a creep at the target failed: a free cell 0.4-0.9 m from it on another side, the
    nearest one the map reaches, driven to before creeping again (the desk seen end-on from
    the door, its front free beside the chair)."""

    goal: tuple[float, float] | None = None
    since: int = 0
    tried: list[tuple[float, float]] = field(default_factory=list)

    def start(self, observation: Observation, navigator: Navigator,
              target_at: tuple[float, float]) -> bool:
        ox, oy = observation.odom.pose.position[:2]
        self.tried.append((ox, oy))
        grid = navigator.grid
        if not isinstance(grid, DepthMap | MapGrid):  # needs to know what was seen free
            return False
        spot = side_spot(grid, (ox, oy), target_at, self.tried, navigator.config.robot_radius_m)
        if spot is None:
            return False
        self.goal, self.since = spot, observation.stamp_ns
        return True

    def step(self, observation: Observation, navigator: Navigator) -> Velocity | None:
        """Toward the side goal; None when there is none (or it is reached, or timed out)."""
        if self.goal is None:
            return None
        if (distance_to(observation, *self.goal) < 0.2
                or observation.stamp_ns - self.since > CREEP_NS):
            self.goal = None
            return None
        return navigator.drive_to(observation, *self.goal, 0.15)


def side_spot(grid: FrontierGrid, start: tuple[float, float], target: tuple[float, float],
              tried: list[tuple[float, float]], robot_radius_m: float,
              near_m: float = 0.4, far_m: float = 0.9) -> tuple[float, float] | None:
    """The observed free cell between ``near_m`` and ``far_m`` of ``target`` that is nearest
    to ``start`` by travel and more than near_m from every spot in ``tried``; None if none."""
    (sx, sy), (tx, ty) = start, target
    res, origin = grid.resolution, grid.origin
    lo = np.floor((np.array([min(sx, tx), min(sy, ty)]) - 1.5 - origin) / res).astype(int)
    hi = np.floor((np.array([max(sx, tx), max(sy, ty)]) + 1.5 - origin) / res).astype(int)
    window = (max(0, int(lo[1])), min(grid.cells, int(hi[1]) + 1),
              max(0, int(lo[0])), min(grid.cells, int(hi[0]) + 1))
    r0, r1, c0, c1 = window
    if r0 >= r1 or c0 >= c1:
        return None
    travel = travel_field(grid, start, window, robot_radius_m + 0.05, CLEARANCE_M)
    xs = origin + (np.arange(c0, c1) + 0.5) * res
    ys = origin + (np.arange(r0, r1) + 0.5) * res
    gx, gy = np.meshgrid(xs, ys)
    to_target = np.hypot(gx - tx, gy - ty)
    ok = (np.isfinite(travel.distance) & grid.free_cells[r0:r1, c0:c1]
          & (to_target >= near_m) & (to_target <= far_m))
    for px, py in tried:
        ok &= np.hypot(gx - px, gy - py) > near_m
    if not ok.any():
        return None
    best = int(np.argmin(np.where(ok, travel.distance, np.inf)))
    return float(gx.flat[best]), float(gy.flat[best])
