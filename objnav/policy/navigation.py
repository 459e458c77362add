"""Getting somewhere on purpose, shared by the strategies that do: fast-marching paths over the
map (or over obstacles grown from depth when the brain does not map), steering round what is in
view, backing off when forward commands do not move the robot, and the target rule — the target
in view or remembered is approached, as by the paper's decision node."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from objnav.mapping.grid import MapGrid
from objnav.messages.convert import Detection, Velocity
from objnav.planning import FastMarchingPlanner, PlanningGrid, PlanStatus
from objnav.planning.grid import Points
from objnav.policy.approach import Preference, Spot, approach_spots, line_of_sight
from objnav.policy.base import (
    Observation,
    PolicyConfig,
    SearchRevision,
    approach,
    bearing_of,
    best_of_class,
    steer,
    steer_searching,
)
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
# SearchRevision.SIDES_FIRST (SpotApproach): how close to the approach spot counts as there; the
# spot chosen again this often while the robot drives to it (the map grows as it nears) and kept
# unless another is cheaper by SWITCH_GAIN_M, or at once when the target's estimate moved
# MOVED_M; at the spot, facing the target (within FACING_RAD) without CREEP_PROGRESS_M closer in
# CREEP_STALL_NS, driving there without 0.2 m closer in DRIVE_STALL_NS, or UNREACHABLE_PLANS
# plans in a row without a path, and the spot is given up for the next.
SPOT_REACHED_M = 0.2
CHOOSE_NS = 1_000_000_000
SWITCH_GAIN_M = 0.5
MOVED_M = 0.3
FACING_RAD = 0.3
CREEP_PROGRESS_M = 0.05
CREEP_STALL_NS = 3_000_000_000
DRIVE_STALL_NS = 6_000_000_000
UNREACHABLE_PLANS = 3
# SearchRevision.SIDES_NEAR: within this of the spot and NEAR_STALL_NS without NEAR_PROGRESS_M
# nearer (the way ahead blocked at the stop distance), the robot is as near as it gets: there.
SPOT_NEAR_M = 0.5
NEAR_PROGRESS_M = 0.05
NEAR_STALL_NS = 1_000_000_000
PATH_STALL_NS = 4_000_000_000
# SearchRevision.VIEW_AWARE: on the way to the spot, within PolicyConfig.arrive_distance_m of the
# target with a line of sight to it, the robot is there (and turns to the target), once within
# GLANCED_M of a place.
GLANCED_M = 0.3
# ... and there, with the target in view, it creeps at this speed while the target is within
# CREEP_AIM_RAD of the image's centre (turns to it first).
CREEP_MPS = 0.15
CREEP_AIM_RAD = 0.15
# On the way to the spot a heading is driven with this much free depth (steer's rule for a goal
# this far): the path winds between furniture there, and asking for the full metre of free
# depth held the robot turning on the spot beside a table.
SPOT_ROOM_M = 0.8
# Not moved for this long, whatever the commands (turning to and fro in a doorway): back off.
WEDGED_NS = 10_000_000_000
# SearchRevision.PROGRESS_AWARE: a search turn (steer with no heading free) is held from one step to the
# next when they are at most this far apart (a control step is 0.1 s).
SEARCH_HOLD_NS = 250_000_000
# ... and once it has turned this far without a heading freeing up, the robot backs off: nothing
# free with the goal in view, it stood within a few centimetres of a door jamb, and a heading
# found further round led away from the door and back to the jamb, 8 s a round.
SEARCH_TURN_RAD = math.pi / 2
# Turning in place to and fro (the turn's sign changing TO_AND_FRO_FLIPS times within
# TO_AND_FRO_NS) without moving 5 cm: back off, long before WEDGED_NS.
TO_AND_FRO_NS = 2_000_000_000
TO_AND_FRO_FLIPS = 4
# Blocked driving forward with what is ahead free: the robot touches something beside it (a door
# jamb, a chair's corner below the camera's view), on the side of the nearest obstacle cell of the
# grid within CONTACT_M of its centre and within CONTACT_RAD of its heading. That place counts as
# an obstacle BUMP_MARGIN_M wider than the grid's for BUMP_NS: the plan after the back-off led
# along the same edge into the same corner, 3-4 times in a row.
CONTACT_M = 0.3
CONTACT_RAD = math.pi / 2 + 0.15
BUMP_MARGIN_M = 0.08
BUMP_NS = 30_000_000_000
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
        self._backing_turn = 0.0  # PROGRESS_AWARE: the turn the back-off started with, kept to its end
        self._back_offs = 0
        self._still_since: tuple[int, float, float] | None = None
        self._progress_aware = config.search_revision >= SearchRevision.PROGRESS_AWARE
        self._base_grid: PlanningGrid = self.depth_map  # the grid without the bumps
        self._search_turn: tuple[float, int] | None = None  # PROGRESS_AWARE: its sign, when last made
        self._searched_rad = 0.0  # PROGRESS_AWARE: how far the search turn under way has turned
        self._turns: _Turns | None = _Turns() if self._progress_aware else None
        self.bumps: list[Bump] = []  # PROGRESS_AWARE: where the robot was blocked, for a while

    def observe(self, observation: Observation) -> None:
        self.path = None
        if observation.grid is not None:
            self._base_grid = observation.grid
            self.planner.grid = observation.grid
        if self.bumps:
            stamp = observation.stamp_ns
            self.bumps = [b for b in self.bumps if b.until_ns > stamp]
            self.planner.grid = (BumpedGrid(self._base_grid, tuple(self.bumps)) if self.bumps
                                 else self._base_grid)
        if observation.grid is None:
            (x, y, _), yaw = observation.odom.pose.position, observation.odom.pose.yaw
            if observation.obstacles is not None:
                self.depth_map.update(observation.obstacles, x, y, yaw, half_fov(observation))
            # Where the robot drove is free, whatever points from drifted poses say.
            self.depth_map.visit(x, y)

    @property
    def grid(self) -> PlanningGrid:
        """The grid planned on: the brain's map when it gives one, else the depth map (without
        the places the robot was blocked at, which only the planner sees)."""
        return self._base_grid

    def steer(self, bearing: float, distance: float, observation: Observation) -> Velocity:
        """objnav.policy.base.steer; from SearchRevision.PROGRESS_AWARE a search turn (no heading free)
        goes on the way it started while the steps follow one another."""
        if not self._progress_aware:
            return steer(bearing, distance, observation, self.config)
        if self._backing_until is not None:  # unstick overrides it: no search is under way
            self._search_turn, self._searched_rad = None, 0.0
            return steer(bearing, distance, observation, self.config)
        stamp, held = observation.stamp_ns, self._search_turn
        searching = held[0] if held is not None and stamp - held[1] <= SEARCH_HOLD_NS else None
        velocity, sign = steer_searching(bearing, distance, observation, self.config, searching)
        if sign is None:
            self._search_turn, self._searched_rad = None, 0.0
            return velocity
        if searching is None:
            self._searched_rad = 0.0
        elif velocity.linear == 0.0:
            assert held is not None
            self._searched_rad += abs(velocity.angular) * (stamp - held[1]) / 1e9
        self._search_turn = (sign, stamp)
        if self._searched_rad > SEARCH_TURN_RAD:
            self._search_turn, self._searched_rad = None, 0.0
            return self._back_off(stamp, math.copysign(BACK_OFF_TURN, sign))
        return velocity

    def approach(self, detection: Detection, observation: Observation) -> Velocity:
        """objnav.policy.base.approach, steering as ``steer`` does."""
        config = self.config
        if not self._progress_aware or observation.intrinsics is None:
            return approach(detection, observation, config)
        bearing = bearing_of(detection, observation.intrinsics)
        distance = detection.position[2] if detection.position else math.inf
        if distance <= config.stop_distance_m:
            return approach(detection, observation, config)
        return self.steer(bearing, distance, observation)

    def drive_to(self, observation: Observation, x: float, y: float, radius_m: float,
                 room_m: float | None = None, keep_clear: bool = False) -> Velocity:
        """Toward (x, y) along the fast-marching path (replanned every REPLAN_NS, when the goal
        changes or the waypoint is reached); straight at it when no path is known. The free
        depth a heading needs to be driven grows with the distance to the goal up to 1 m;
        ``room_m`` caps that distance (near furniture, where the path winds). ``keep_clear``
        (SearchRevision.VIEW_AWARE's last metre): the waypoint is the farthest point of the path
        within the planner's lookahead that a straight line from the robot reaches without
        crossing an obstacle (``clear_waypoint``)."""
        ox, oy = observation.odom.pose.position[:2]
        due = (self._waypoint is None or observation.stamp_ns - self._planned_at >= REPLAN_NS
               or math.hypot(self._waypoint[0] - ox, self._waypoint[1] - oy) < 0.2
               or self._planned_for != (x, y))
        if due:
            plan = self.planner.plan((ox, oy), (x, y), radius_m)
            self.status, self.cost = plan.status, plan.cost
            reachable = plan.status is not PlanStatus.UNREACHABLE
            self._waypoint = plan.waypoint if reachable else (x, y)
            # PROGRESS_AWARE: while a place the robot was blocked at weighs on the plans, the straight line
            # to the waypoint cut the path's corner round it into the same chair.
            keep_clear = keep_clear or bool(self.bumps)
            if keep_clear and reachable and plan.waypoint is not None:
                self._waypoint = clear_waypoint(self.planner.grid, (ox, oy), plan.path,
                                                plan.waypoint, self.planner.lookahead_m)
            self.path = plan.path if reachable else None
            self._planned_at, self._planned_for = observation.stamp_ns, (x, y)
        wx, wy = self._waypoint if self._waypoint is not None else (x, y)
        distance = distance_to(observation, x, y)
        return self.steer(bearing_to(observation, wx, wy),
                          distance if room_m is None else min(distance, room_m), observation)

    def unstick(self, observation: Observation, velocity: Velocity,
                turn: float | None = None) -> Velocity:
        """Back off when forward commands have not moved the robot for a while (a door jamb
        or table corner beside the robot, out of the camera's view) or any commands for longer
        (turning to and fro in a doorway), turning at ``turn`` rad/s or, by default, to either
        side in turn (which side the obstacle is on is not known). From SearchRevision.PROGRESS_AWARE also
        when turns in place change sides TO_AND_FRO_FLIPS times in TO_AND_FRO_NS without the
        robot moving; blocked driving forward, the place it touches (``contact``) weighs on the
        plans for BUMP_NS, and by default the back-off turns away from it."""
        x, y = observation.odom.pose.position[:2]
        stamp = observation.stamp_ns
        turn_given = turn
        if turn is None:
            turn = BACK_OFF_TURN if self._back_offs % 2 else -BACK_OFF_TURN
        if self._backing_until is not None:
            if stamp < self._backing_until:
                return Velocity(-0.15, self._backing_turn if self._progress_aware else turn)
            self._backing_until = None
            self._waypoint = None  # replan from where the robot ended up
        self._still_since, wedged = _stalled(self._still_since, stamp, x, y, WEDGED_NS)
        if wedged:
            return self._back_off(stamp, turn)
        if self._turns is not None and self._turns.to_and_fro(stamp, x, y, velocity):
            return self._back_off(stamp, turn)
        if velocity.linear <= 0:
            self._moving_since = None
            return velocity
        self._moving_since, blocked = _stalled(self._moving_since, stamp, x, y, BLOCKED_NS)
        if blocked:
            if self._progress_aware:
                touched = contact(self._base_grid, x, y, observation.odom.pose.yaw,
                                  self.config.robot_radius_m)
                if touched is not None:
                    self.bumps.append(Bump(*touched, self.config.robot_radius_m + BUMP_MARGIN_M,
                                           stamp + BUMP_NS))
                    if turn_given is None:
                        side = math.atan2(touched[1] - y, touched[0] - x) - observation.odom.pose.yaw
                        turn = -math.copysign(BACK_OFF_TURN, math.remainder(side, 2 * math.pi))
            return self._back_off(stamp, turn)
        return velocity

    def _back_off(self, stamp_ns: int, turn: float) -> Velocity:
        self._backing_until = stamp_ns + BACK_OFF_NS
        self._backing_turn = turn
        self._back_offs += 1
        if self._turns is not None:
            self._turns.clear()
        return Velocity(-0.15, turn)

    @property
    def backing_off(self) -> bool:
        return self._backing_until is not None


def clear_waypoint(grid: PlanningGrid, start: tuple[float, float],
                   path: tuple[tuple[float, float], ...], waypoint: tuple[float, float],
                   lookahead_m: float) -> tuple[float, float]:
    """``waypoint`` if the straight line to it from ``start`` crosses no occupied cell, else the
    farthest point of ``path`` within ``lookahead_m`` along it that such a line reaches (the
    next one if none does). The planner's waypoint is the cell nearest the goal within its
    lookahead: round the corner of a chair beside the robot, below the camera's view, the line
    to it cut through the corner and the robot ran into the chair, 1.05 m from the cup."""
    if _line_clear(grid, start, waypoint) or len(path) < 2:
        return waypoint
    travelled, best = 0.0, path[1]
    for previous, point in itertools.pairwise(path):
        travelled += math.dist(previous, point)
        if travelled > lookahead_m:
            break
        if _line_clear(grid, start, point):
            best = point
    return best


def _line_clear(grid: PlanningGrid, a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether the segment a-b crosses no occupied cell of ``grid`` (the robot's own cell and
    those within a cell of it aside: noise may have put a grown obstacle over it)."""
    res = grid.resolution
    count = max(2, math.ceil(math.dist(a, b) / (res / 2)) + 1)
    along = np.linspace(0.0, 1.0, count)
    xs, ys = a[0] + along * (b[0] - a[0]), a[1] + along * (b[1] - a[1])
    xs, ys = xs[along * math.dist(a, b) > 1.5 * res], ys[along * math.dist(a, b) > 1.5 * res]
    if xs.size == 0:
        return True
    rows, cols = grid.index(xs, ys)
    r0, r1 = int(rows.min()), int(rows.max()) + 1
    c0, c1 = int(cols.min()), int(cols.max()) + 1
    if r0 < 0 or c0 < 0 or r1 > grid.cells or c1 > grid.cells:
        return False
    occupied = grid.occupied((r0, r1, c0, c1))
    return not bool(occupied[rows - r0, cols - c0].any())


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
class Bump:
    """A place the robot was blocked at: the point it touched, what it weighs on the plans
    (cells within ``radius_m`` of it count as occupied) and until when."""

    x: float
    y: float
    radius_m: float
    until_ns: int


@dataclass(eq=False)
class BumpedGrid:
    """``base`` with the cells within each bump's radius of it occupied as well (what the
    planner reads). A dataclass: a replay snapshot may hold one."""

    base: PlanningGrid
    bumps: tuple[Bump, ...]
    resolution: float = field(init=False)
    cells: int = field(init=False)
    origin: float = field(init=False)
    inflated_m: float = field(init=False)

    def __post_init__(self) -> None:
        base = self.base
        self.resolution, self.cells = base.resolution, base.cells
        self.origin, self.inflated_m = base.origin, base.inflated_m

    def index(self, x: Points, y: Points) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        return self.base.index(x, y)

    def occupied(self, window: tuple[int, int, int, int]) -> npt.NDArray[np.bool_]:
        r0, r1, c0, c1 = window
        occupied = np.array(self.base.occupied(window), dtype=bool)
        res, origin = self.resolution, self.origin
        xs = origin + (np.arange(c0, c1) + 0.5) * res
        ys = origin + (np.arange(r0, r1) + 0.5) * res
        for bump in self.bumps:
            occupied |= np.hypot(xs[None, :] - bump.x, ys[:, None] - bump.y) <= bump.radius_m
        return occupied


def window_around(grid: PlanningGrid, x: float, y: float,
                  half_m: float) -> tuple[int, int, int, int] | None:
    """The grid's cells (rows r0:r1, columns c0:c1) within half_m of (x, y) along each axis,
    clipped to the grid; None when none of it lies on the grid."""
    rows, cols = grid.index(np.array([x - half_m, x + half_m]), np.array([y - half_m, y + half_m]))
    r0, r1 = max(0, int(rows[0])), min(grid.cells, int(rows[1]) + 1)
    c0, c1 = max(0, int(cols[0])), min(grid.cells, int(cols[1]) + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    return r0, r1, c0, c1


def contact(grid: PlanningGrid, x: float, y: float, yaw: float,
            robot_radius_m: float) -> tuple[float, float] | None:
    """Where the robot at (x, y, yaw), blocked driving forward with what is ahead free, most
    likely touches something: on its rim toward the middle of the grid's occupied cells within
    CONTACT_M of its centre and CONTACT_RAD of its heading (a grid grown by the robot's radius
    has them next to its centre on the side it touches); None when there are none, or as many on
    either side (which side is not known)."""
    res = grid.resolution
    window = window_around(grid, x, y, CONTACT_M)
    if window is None:
        return None
    r0, r1, c0, c1 = window
    occupied = grid.occupied(window)
    dx = np.broadcast_to(grid.origin + (np.arange(c0, c1) + 0.5) * res - x, occupied.shape)
    dy = np.broadcast_to((grid.origin + (np.arange(r0, r1) + 0.5) * res - y)[:, None],
                         occupied.shape)
    side = np.abs(np.remainder(np.arctan2(dy, dx) - yaw + math.pi, 2 * math.pi) - math.pi)
    near = occupied & (np.hypot(dx, dy) <= CONTACT_M) & (side <= CONTACT_RAD)
    if not near.any():
        return None
    mx, my = float(dx[near].mean()), float(dy[near].mean())
    if math.hypot(mx, my) < res:
        return None
    angle = math.atan2(my, mx)
    rim = robot_radius_m + 0.02
    return x + rim * math.cos(angle), y + rim * math.sin(angle)


@dataclass
class _Turns:
    """SearchRevision.PROGRESS_AWARE: when the turn in place changed sides lately, while the robot stayed
    within 5 cm of one place (``mark``). A dataclass: a replay snapshot holds it."""

    mark: tuple[float, float] | None = None
    sign: float = 0.0
    flips: list[int] = field(default_factory=list)

    def clear(self) -> None:
        self.mark, self.sign, self.flips = None, 0.0, []

    def to_and_fro(self, stamp_ns: int, x: float, y: float, velocity: Velocity) -> bool:
        """Whether the turns in place changed sides TO_AND_FRO_FLIPS times within the last
        TO_AND_FRO_NS without the robot moving 5 cm (the record is then cleared)."""
        if self.mark is None or math.hypot(x - self.mark[0], y - self.mark[1]) > 0.05:
            self.clear()
            self.mark = (x, y)
        if velocity.linear != 0.0 or abs(velocity.angular) < 0.2:
            return False
        sign = math.copysign(1.0, velocity.angular)
        if self.sign and sign != self.sign:
            self.flips.append(stamp_ns)
        self.sign = sign
        self.flips = [t for t in self.flips if stamp_ns - t <= TO_AND_FRO_NS]
        if len(self.flips) >= TO_AND_FRO_FLIPS:
            self.clear()
            return True
        return False


@dataclass(frozen=True)
class TargetStep:
    velocity: Velocity
    instance_id: int
    # Set on the step the rule takes over (the strategy publishes a decision then).
    reason: str | None = None
    # An approach side chosen or given up at this step (published as a decision too).
    note: str | None = None

    @property
    def summary(self) -> str:
        """What the strategy's decision at this step says."""
        return "; ".join(part for part in (self.reason, self.note) if part)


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
        self._spots = (SpotApproach(config, navigator)
                       if config.search_revision >= SearchRevision.SIDES_FIRST else None)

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
        if self._spots is not None:
            at = (remembered.x, remembered.y) if remembered is not None else None
            velocity = self._spots.act(observation, target, at)
            instance = (remembered.instance_id if remembered is not None else
                        int(target.instance_id) if target is not None
                        and target.instance_id.isdigit() else -1)
            notes = self._spots.take_notes()
            return TargetStep(velocity, instance, reason, "; ".join(notes) if notes else None)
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
                velocity = self.navigator.approach(target, observation)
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


@dataclass
class _Progress:
    """When the robot last got ``step_m`` closer to something."""

    step_m: float
    since: int = 0
    best: float = math.inf

    def stalled_ns(self, stamp_ns: int, distance: float) -> int:
        """How long (ns) since the last progress, ``distance`` being the current distance."""
        if not math.isfinite(self.best) or distance < self.best - self.step_m:
            self.since, self.best = stamp_ns, distance
        return stamp_ns - self.since

    def reset(self) -> None:
        self.best = math.inf


class SpotApproach:
    """The target rule of SearchRevision.SIDES_FIRST, once the target's position is known: to
    the approach spot chosen on the map (objnav.policy.approach), there turned to the target and
    creeping at it by sight while that brings it closer; a spot that stops bringing the robot
    closer (or has no path) is given up for the next cheapest at once. Until the map shows the
    ring round the target (seen from afar), toward the target along the map."""

    def __init__(self, config: PolicyConfig, navigator: Navigator) -> None:
        self.config = config
        self.navigator = navigator
        self.spot: Spot | None = None
        self.at_spot = False
        self.tried: list[tuple[float, float]] = []
        self._chosen_at: int | None = None
        self._chosen_for: tuple[float, float] | None = None
        self._unreachable = 0
        self._creep = _Progress(CREEP_PROGRESS_M)
        self._drive = _Progress(0.2)
        self._drive_path = _Progress(0.2)  # SIDES_NEAR: along the planned path
        self._near = _Progress(NEAR_PROGRESS_M)
        self._near_counts = config.search_revision >= SearchRevision.SIDES_NEAR
        self._prefer = Preference() if config.search_revision >= SearchRevision.VIEW_AWARE else None
        self._glanced: list[tuple[float, float]] = []  # VIEW_AWARE: where _near_enough held
        self._blocked_since: int | None = None
        self._facing_since: int | None = None
        self._notes: list[str] = []

    def take_notes(self) -> list[str]:
        """The spots chosen and given up since the last call."""
        notes, self._notes = self._notes, []
        return notes

    def _choose(self, observation: Observation, target: tuple[float, float]) -> None:
        """Keep the spot or choose one: on the first call, when the target's estimate moved,
        every CHOOSE_NS while driving to the spot, after one was given up."""
        moved = self._chosen_for is not None and math.dist(self._chosen_for, target) > MOVED_M
        due = (self._chosen_at is None or moved
               or (not self.at_spot and observation.stamp_ns - self._chosen_at >= CHOOSE_NS))
        grid = self.navigator.grid
        if not due or not isinstance(grid, DepthMap | MapGrid):  # needs what was seen free
            return
        ox, oy = observation.odom.pose.position[:2]
        spots = approach_spots(grid, (ox, oy), target, self.tried, self.config.robot_radius_m,
                               CLEARANCE_M, self._prefer)
        if not spots and self.tried:
            # Every side tried: the map or the estimate may have changed since; again from all.
            self.tried.clear()
            spots = approach_spots(grid, (ox, oy), target, self.tried,
                                   self.config.robot_radius_m, CLEARANCE_M, self._prefer)
        self._chosen_at, self._chosen_for = observation.stamp_ns, target
        current = self.spot
        if current is not None and not moved and spots:
            same = min(spots, key=lambda s: (math.hypot(s.x - current.x, s.y - current.y), s.cost))
            if (math.hypot(same.x - current.x, same.y - current.y) <= 0.1
                    and same.cost <= spots[0].cost + SWITCH_GAIN_M):
                return
        best = spots[0] if spots else None
        if best == current:
            return
        self.spot, self.at_spot, self._unreachable = best, False, 0
        self._creep.reset()
        self._drive.reset()
        self._drive_path.reset()
        self._near.reset()
        self._blocked_since = None
        if best is not None:
            self._notes.append(f"approach side: {best.x:.2f}, {best.y:.2f} "
                               f"({best.cost:.1f} m, sees the target)")

    def _give_up(self, why: str) -> Velocity:
        assert self.spot is not None
        self.tried.append((self.spot.x, self.spot.y))
        self._notes.append(f"approach side {self.spot.x:.2f}, {self.spot.y:.2f} given up: {why}")
        self.spot, self.at_spot, self._chosen_at = None, False, None
        return Velocity()

    def act(self, observation: Observation, seen: Detection | None,
            target: tuple[float, float] | None) -> Velocity:
        """The step toward the target: ``seen`` its detection in view (or None), ``target`` its
        remembered position (None while no view of it had depth)."""
        config = self.config
        if target is None:
            assert seen is not None
            return self.navigator.approach(seen, observation)
        self._choose(observation, target)
        spot, stamp = self.spot, observation.stamp_ns
        if spot is None:
            return self._without_spot(observation, seen, target)
        if not self.at_spot:
            distance = distance_to(observation, spot.x, spot.y)
            if (distance >= SPOT_REACHED_M and not self._as_near_as_it_gets(stamp, distance)
                    and not self._near_enough(observation, seen, target)):
                navigator = self.navigator
                if navigator.status is PlanStatus.UNREACHABLE:
                    self._unreachable += 1
                    navigator.status = PlanStatus.OK  # counted once per plan
                if self._unreachable >= UNREACHABLE_PLANS:
                    return self._give_up("no path there")
                if self._drive_stalled(stamp, distance):
                    return self._give_up("no progress driving there")
                return navigator.drive_to(observation, spot.x, spot.y, SPOT_REACHED_M / 2,
                                          SPOT_ROOM_M, keep_clear=self._prefer is not None)
            self.at_spot, self._facing_since = True, None
            self._creep.reset()
        # There: turn to the target, then creep at it by sight while that brings it closer.
        if self._near_counts and seen is not None:
            return self._creep_at(observation, seen, target, stamp)
        bearing = bearing_to(observation, *target)
        if abs(bearing) > FACING_RAD or seen is None:
            self._creep.reset()
            if abs(bearing) <= FACING_RAD:  # facing where it was, and it is not in view
                if self._facing_since is None:
                    self._facing_since = stamp
                if stamp - self._facing_since > CREEP_STALL_NS:
                    return self._give_up("the target is not in view from there")
            turn = max(-config.max_angular_rps, min(config.max_angular_rps, 2.5 * bearing))
            return Velocity(0.0, math.copysign(max(abs(turn), 0.3), bearing))
        self._facing_since = None
        depth = seen.position[2] if seen.position is not None else distance_to(observation, *target)
        if self._creep.stalled_ns(stamp, depth) > CREEP_STALL_NS:
            return self._give_up("no progress creeping at it")
        return self.navigator.approach(seen, observation)

    def _creep_at(self, observation: Observation, seen: Detection, target: tuple[float, float],
                  stamp_ns: int) -> Velocity:
        """SearchRevision.SIDES_NEAR, at the spot with the target in view: straight at it by
        its bearing in the image, forward while what is ahead is beyond the stop distance; given
        up when that stops bringing it closer. (Revision 1 turned by the remembered position and
        steered round what was ahead: a table's edge 0.6 m off sent it to the free edge of the
        view and back, 10 s at one spot.)"""
        config = self.config
        self._facing_since = None
        depth = seen.position[2] if seen.position is not None else distance_to(observation, *target)
        if self._creep.stalled_ns(stamp_ns, depth) > CREEP_STALL_NS:
            return self._give_up("no progress creeping at it")
        assert observation.intrinsics is not None  # a detection came with a camera frame
        bearing = bearing_of(seen, observation.intrinsics)
        turn = max(-config.max_angular_rps, min(config.max_angular_rps, 2.5 * bearing))
        if abs(bearing) > CREEP_AIM_RAD:
            return Velocity(0.0, math.copysign(max(abs(turn), 0.3), bearing))
        if depth <= config.stop_distance_m:
            return Velocity(0.0, turn)
        if observation.front_clearance_m <= config.stop_distance_m:
            # Aimed at it and held at the stop distance short of it: no creep will get closer.
            if self._blocked_since is None:
                self._blocked_since = stamp_ns
            if (depth > config.arrive_distance_m
                    and stamp_ns - self._blocked_since > NEAR_STALL_NS):
                return self._give_up("the way to it is blocked")
            return Velocity(0.0, turn)
        self._blocked_since = None
        return Velocity(CREEP_MPS, turn)

    def _drive_stalled(self, stamp_ns: int, distance: float) -> bool:
        """Whether the drive to the spot stopped bringing the robot closer: DRIVE_STALL_NS
        without 0.2 m closer in a straight line; from SearchRevision.SIDES_NEAR, PATH_STALL_NS
        without 0.2 m closer in a straight line or along the planned path (a path round a table
        need not near the spot in a straight line; pressed against what the map does not show,
        the robot got nowhere for 6 s)."""
        straight = self._drive.stalled_ns(stamp_ns, distance)
        if not self._near_counts:
            return straight > DRIVE_STALL_NS
        cost = self.navigator.cost
        along = self._drive_path.stalled_ns(stamp_ns, cost) if math.isfinite(cost) else straight
        return min(straight, along) > PATH_STALL_NS

    def _near_enough(self, observation: Observation, seen: Detection | None,
                     target: tuple[float, float]) -> bool:
        """SearchRevision.VIEW_AWARE, on the way to the spot with the target out of view: within
        arrive_distance_m of it, with a line of sight to it on the map, and not within
        GLANCED_M of a place this held before: there (the robot turns to the target). Driving
        at a spot beside the target, the robot was within the success radius seconds before it
        turned to look at the target."""
        if self._prefer is None or seen is not None:
            return False
        if distance_to(observation, *target) > self.config.arrive_distance_m:
            return False
        x, y = observation.odom.pose.position[:2]
        if any(math.hypot(x - gx, y - gy) <= GLANCED_M for gx, gy in self._glanced):
            return False
        grid = self.navigator.grid
        if not isinstance(grid, DepthMap | MapGrid):
            return False
        visible, _ = line_of_sight(grid.occupied_cells, grid.origin, grid.resolution,
                                   np.array([x]), np.array([y]), target)
        if not bool(visible[0]):
            return False
        self._glanced.append((x, y))
        return True

    def _as_near_as_it_gets(self, stamp_ns: int, distance: float) -> bool:
        """SearchRevision.SIDES_NEAR: within SPOT_NEAR_M of the spot and no nearer for
        NEAR_STALL_NS (what is ahead holds the robot at the stop distance)."""
        if not self._near_counts or distance >= SPOT_NEAR_M:
            self._near.reset()
            return False
        return self._near.stalled_ns(stamp_ns, distance) > NEAR_STALL_NS

    def _without_spot(self, observation: Observation, seen: Detection | None,
                      target: tuple[float, float]) -> Velocity:
        """No spot on the map (the ring round the target not seen yet): toward the target along
        the map, by sight once it is near and in view; remembered near but not in view, turn
        round to find it."""
        config = self.config
        if seen is not None:
            depth = seen.position[2] if seen.position is not None else math.inf
            if depth <= APPROACH_M:
                return self.navigator.approach(seen, observation)
        elif distance_to(observation, *target) < TARGET_HERE_M:
            bearing = bearing_to(observation, *target)
            turn = bearing if abs(bearing) > 0.15 else 1.0  # faced it and it is not there: look
            return Velocity(0.0, math.copysign(config.max_angular_rps * 0.6, turn))
        return self.navigator.drive_to(observation, *target, 0.5)
