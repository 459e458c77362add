"""The decision node's random move on the map: when nothing related is in view, drive to a
place drawn at random among those the map shows free and reachable, away from where the robot
has already been.

The paper's robot "moves randomly" when it sees nothing related. Turning to a random heading and
driving a random distance (objnav.policy.random_search, the Random Search baseline) mostly keeps
a robot inside the room it is in: a doorway is a narrow slice of the headings. Drawing the goal
from the free cells of the map instead, each weighted by how far it lies from the robot's trail,
gives the doorways and the far ends of corridors their share, and keeps the robot from searching
the same floor twice. There is no prior in it: which object might be where plays no part. The
first move of an episode is a full turn on the spot, so that the first draw is made on a map of
the whole surroundings. Since SearchRevision.VIEW_AWARE the turn at a goal reached shows what the
map has not seen within reach and no more (look_sweep): part of a turn, the shorter way round.
Since SearchRevision.PROGRESS_AWARE the decision node finishes a look-around before it chooses a related
object (look_step).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from objnav.mapping.grid import MapGrid
from objnav.messages.convert import Velocity
from objnav.planning import PlanStatus
from objnav.policy.base import Observation, PolicyConfig, SearchRevision
from objnav.policy.errors import PolicyError
from objnav.policy.exploration import FrontierGrid, frontier_cells, known_window, travel_field
from objnav.policy.navigation import CLEARANCE_M, Navigator, distance_to, half_fov, wrap
from objnav.policy.random_search import RandomSearch

STUCK_NS = 6_000_000_000
UNREACHABLE_PLANS = 3
# A look-around's full turn (the last few degrees are in view already).
FULL_TURN = 2 * math.pi - 0.3
# Goals given up (no progress, no path) rule out the cells near them for this long.
GIVEN_UP_NS = 60_000_000_000


@dataclass(frozen=True)
class RandomMoveWeights:
    min_m: float = 2.0  # goals nearer than this (travel) are not drawn
    max_m: float = 10.0  # nor farther than this
    # Cells nearer than this to the robot's trail are never drawn; beyond it a cell's chance
    # grows with a power of its distance from the trail.
    trail_m: float = 1.0
    trail_power: float = 3.0
    # Cells within unknown_m of unseen space are this many times as likely (past them lies
    # what the robot has not seen; a cell in the middle of a searched room shows nothing new).
    unknown_m: float = 1.0
    unknown_gain: float = 10.0
    arrive_m: float = 0.5
    look_first: bool = True  # a full turn before the first draw
    # A full turn at each goal reached: the camera sees 60 degrees, and a doorway beside the
    # way there stays off the map until the robot looks at it.
    look_on_arrival: bool = True
    # SearchRevision.SIDES_FIRST: ... but not where the map shows nothing unknown within this
    # distance (the turn would show what the camera has seen already).
    look_unknown_m: float = 2.5
    given_up_m: float = 1.0
    # SearchRevision.GIVEN_UP_KEPT: this many goals given up within given_up_m of a place rule
    # it out for good (one rules it out for GIVEN_UP_NS).
    given_up_for_good: int = 2
    # SearchRevision.GIVEN_UP_KEPT: a cell this far from the trail is as new as one farther,
    # and a cell's chance falls with its travel distance by exp(-travel / travel_scale_m): the
    # draw sent the robot 10 m back across the flat, past the doorway just seen beside it.
    apart_cap_m: float = 3.0
    travel_scale_m: float = 4.0
    # SearchRevision.VIEW_AWARE: a look on arrival turns only as far as brings into view the unseen
    # cells within look_unknown_m that the map's free space borders and a line of sight reaches
    # (look_sweep), the shorter way round; none where there are none.
    look_sweep: bool = True
    # The unseen cells beside a frontier cell must join into at least this much unseen floor
    # (m², within the map's window) for the cells near it to count as next to unseen space:
    # a pocket the map has not seen behind a table's legs or beside a bed, walled in by what
    # it has seen, shows little (0: every frontier cell counts). 0 for the decision node: at 1
    # in the apartment two teddy-bear searches of 31 never left the kitchen and the office.
    open_min_m2: float = 0.0

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if isinstance(value, float) and not (math.isfinite(value) and value >= 0):
                raise PolicyError(f"random move weight {name} must be a finite number at "
                                  f"least 0, got {value}")


class MoveKind(Enum):
    LOOK = "look"
    GOAL = "goal"
    HEADING = "heading"  # the plain random move, when the map offers nowhere to go


@dataclass(frozen=True)
class Move:
    """What a new random move is: published by the strategy as its decision."""

    kind: MoveKind
    reason: str
    goal: tuple[float, float] | None = None


class RandomMoves:
    """Random moves driven by ``navigator`` (which the owner keeps observing every step)."""

    def __init__(self, config: PolicyConfig, rng: np.random.Generator, navigator: Navigator,
                 weights: RandomMoveWeights | None = None) -> None:
        self.config = config
        self.weights = weights or RandomMoveWeights()
        self._rng = rng
        self._navigator = navigator
        self._headings = RandomSearch(config, rng)
        self._trail: list[tuple[float, float]] = []
        self._kind: MoveKind | None = None
        self._goal: tuple[float, float] | None = None
        self._progress: tuple[int, float] | None = None
        self._unreachable = 0
        self._turned = 0.0
        self._last_yaw: float | None = None
        self._looked = not self.weights.look_first
        self._given_up: list[tuple[int, float, float]] = []  # (when, x, y)
        self._kept = config.search_revision >= SearchRevision.GIVEN_UP_KEPT
        self._view_aware = config.search_revision >= SearchRevision.VIEW_AWARE
        self._look_angle = FULL_TURN  # of the current look, signed: left positive
        self._failures = 0  # goals given up in a row

    @property
    def goal(self) -> tuple[float, float] | None:
        return self._goal

    def note_position(self, observation: Observation) -> None:
        """Every step, moving randomly or not: the trail the draws keep away from."""
        x, y = observation.odom.pose.position[:2]
        if not self._trail or math.hypot(x - self._trail[-1][0], y - self._trail[-1][1]) > 0.25:
            self._trail.append((x, y))

    def interrupt(self) -> None:
        """Another rule drove the robot: the next call starts a new move."""
        self._kind, self._goal = None, None

    def looked_around(self) -> None:
        """SearchRevision.VIEW_AWARE: the owner has just looked around here (at a related object):
        the first move's turn would show the same again."""
        if self._view_aware:
            self._looked = True

    @property
    def looked(self) -> bool:
        """Whether the first move's turn has been made (or is not to be made)."""
        return self._looked

    def look_step(self, observation: Observation) -> Velocity | None:
        """SearchRevision.PROGRESS_AWARE: the step of the look-around in progress; None when there is none
        or it has just ended (the next act starts a new move). The owner finishes a look before
        it chooses, so that it chooses among everything the look shows."""
        if self._kind is not MoveKind.LOOK:
            return None
        if self._done(observation):
            self._kind = None
            return None
        return Velocity(0.0, math.copysign(self.config.max_angular_rps * 0.7, self._look_angle))

    def act(self, observation: Observation) -> tuple[Velocity, Move | None]:
        """The step of the current random move, and the new move when one starts here."""
        move = None
        if self._kind is None or self._done(observation):
            move = self._new_move(observation)
        if self._kind is MoveKind.LOOK:
            return Velocity(0.0, math.copysign(self.config.max_angular_rps * 0.7,
                                               self._look_angle)), move
        if self._kind is MoveKind.GOAL:
            return self._act_on_goal(observation), move
        action = self._headings.act(observation)
        if move is None and action.decision is not None:
            # A heading move ended: the map may show somewhere new by now.
            drawn = self._goal_from_map(observation)
            if drawn is not None:
                move = self._go_to(*drawn)
                return self._act_on_goal(observation), move
            move = Move(MoveKind.HEADING, action.decision.reason)
        return action.velocity, move

    def _act_on_goal(self, observation: Observation) -> Velocity:
        assert self._goal is not None
        return self._navigator.drive_to(observation, *self._goal, self.weights.arrive_m * 0.8)

    def _done(self, observation: Observation) -> bool:
        if self._kind is MoveKind.LOOK:
            yaw = observation.odom.pose.yaw
            if self._last_yaw is not None:
                self._turned += abs(wrap(yaw - self._last_yaw))
            self._last_yaw = yaw
            return self._turned >= abs(self._look_angle)
        if self._kind is MoveKind.HEADING:
            return False  # ends with the heading move (see act)
        assert self._goal is not None
        distance = distance_to(observation, *self._goal)
        if self._navigator.status is PlanStatus.UNREACHABLE:
            self._unreachable += 1
            self._navigator.status = PlanStatus.OK  # counted once per plan
        if self._progress is None or distance < self._progress[1] - 0.2:
            self._progress = (observation.stamp_ns, distance)
        stuck = observation.stamp_ns - self._progress[0] > STUCK_NS
        return (distance < self.weights.arrive_m or stuck
                or self._unreachable >= UNREACHABLE_PLANS)

    def _new_move(self, observation: Observation) -> Move:
        self._progress, self._unreachable = None, 0
        arrived = False
        if self._kind is MoveKind.GOAL and self._goal is not None:
            arrived = distance_to(observation, *self._goal) < self.weights.arrive_m
            self._failures = 0 if arrived else self._failures + 1
            if not arrived:
                self._given_up.append((observation.stamp_ns, *self._goal))
        look = FULL_TURN if not self._looked else 0.0
        if self._looked and arrived and self.weights.look_on_arrival:
            look = self._arrival_look(observation)
        if look:
            why = "looking around first" if not self._looked else "there: looking around"
            if abs(look) < FULL_TURN:
                why += f" ({math.degrees(abs(look)):.0f} degrees {'left' if look > 0 else 'right'})"
            self._looked, self._look_angle = True, look
            self._kind, self._goal, self._turned, self._last_yaw = MoveKind.LOOK, None, 0.0, None
            return Move(MoveKind.LOOK, why)
        # Two goals given up in a row: the map is wrong here (odometry drift closes a doorway
        # or opens a wall); a move by what the camera sees gets the robot out.
        drawn = self._goal_from_map(observation) if self._failures < 2 else None
        if drawn is None:
            why = "the map shows nowhere new" if self._failures < 2 else "two goals given up"
            self._kind, self._goal, self._failures = MoveKind.HEADING, None, 0
            self._headings = RandomSearch(self.config, self._rng)  # starts with a new move
            return Move(MoveKind.HEADING, f"{why}: random heading")
        return self._go_to(*drawn)

    def _arrival_look(self, observation: Observation) -> float:
        """The turn at a goal reached (rad, signed; 0: none): a full one where a turn could show
        something new (_unseen_near) before SearchRevision.VIEW_AWARE, since just as far as the
        unseen within reach needs (look_sweep)."""
        if not (self._view_aware and self.weights.look_sweep):
            return FULL_TURN if self._unseen_near(observation) else 0.0
        grid: FrontierGrid = (observation.grid if isinstance(observation.grid, MapGrid)
                              else self._navigator.depth_map)
        (x, y, _), yaw = observation.odom.pose.position, observation.odom.pose.yaw
        return look_sweep(grid, x, y, yaw, self.weights.look_unknown_m, half_fov(observation))

    def _unseen_near(self, observation: Observation) -> bool:
        """Whether a turn here could show something new: before SearchRevision.SIDES_FIRST
        always; since, when the map has unknown cells within look_unknown_m of the robot;
        since SearchRevision.GIVEN_UP_KEPT, frontier cells (free beside unknown: what lies
        behind a wall is unknown too, and a turn does not show it)."""
        if self.config.search_revision < SearchRevision.SIDES_FIRST:
            return True
        grid: FrontierGrid = (observation.grid if isinstance(observation.grid, MapGrid)
                              else self._navigator.depth_map)
        x, y = observation.odom.pose.position[:2]
        reach = self.weights.look_unknown_m
        res, origin = grid.resolution, grid.origin
        r0, r1 = (max(0, math.floor((y - reach - origin) / res)),
                  min(grid.cells, math.floor((y + reach - origin) / res) + 1))
        c0, c1 = (max(0, math.floor((x - reach - origin) / res)),
                  min(grid.cells, math.floor((x + reach - origin) / res) + 1))
        if r0 >= r1 or c0 >= c1:
            return True
        ys = origin + (np.arange(r0, r1) + 0.5) * res
        xs = origin + (np.arange(c0, c1) + 0.5) * res
        within = np.hypot(xs[None, :] - x, ys[:, None] - y) <= reach
        if self._kept:
            edge = frontier_cells(grid.free_cells[r0:r1, c0:c1], grid.occupied_cells[r0:r1, c0:c1])
            # Cells on the window's border count unknown beyond it: not a frontier for that.
            edge[[0, -1], :] = False
            edge[:, [0, -1]] = False
            return bool((edge & within).any())
        unknown = ~(grid.free_cells[r0:r1, c0:c1] | grid.occupied_cells[r0:r1, c0:c1])
        return bool((unknown & within).any())

    def _given_up_for_good(self, x: float, y: float) -> bool:
        """SearchRevision.GIVEN_UP_KEPT: given_up_for_good goals given up within given_up_m
        (each way, as the draws rule cells out) of (x, y)."""
        if not self._kept:
            return False
        w = self.weights
        return sum(abs(gx - x) <= w.given_up_m and abs(gy - y) <= w.given_up_m
                   for _, gx, gy in self._given_up) >= w.given_up_for_good

    def _go_to(self, goal: tuple[float, float], travel: float, apart: float) -> Move:
        self._kind, self._goal, self._progress, self._unreachable = MoveKind.GOAL, goal, None, 0
        return Move(MoveKind.GOAL, f"random move to {goal[0]:.1f}, {goal[1]:.1f} ({travel:.1f} m "
                                   f"away, {apart:.1f} m from where the robot has been)", goal)

    def _goal_from_map(self, observation: Observation
                       ) -> tuple[tuple[float, float], float, float] | None:
        """A free, reachable cell drawn with weight (distance from the trail - trail_m) **
        trail_power (times unknown_gain near unseen space), and its travel distance and distance
        from the trail; None when there is none."""
        w = self.weights
        grid: FrontierGrid = (observation.grid if isinstance(observation.grid, MapGrid)
                              else self._navigator.depth_map)
        window = known_window(grid, margin_cells=round(w.unknown_m / grid.resolution) + 1)
        if window is None:
            return None
        x, y = observation.odom.pose.position[:2]
        travel = travel_field(grid, (x, y), window, self.config.robot_radius_m + 0.05, CLEARANCE_M)
        r0, r1, c0, c1 = window
        free = grid.free_cells[r0:r1, c0:c1]
        ok = free & np.isfinite(travel.distance) & (travel.distance >= w.min_m) & (
            travel.distance <= w.max_m)
        if not ok.any():
            return None
        res, origin = grid.resolution, grid.origin
        trail = np.ones(free.shape, dtype=bool)
        for tx, ty in self._trail or [(x, y)]:
            row = math.floor((ty - origin) / res) - r0
            col = math.floor((tx - origin) / res) - c0
            if 0 <= row < r1 - r0 and 0 <= col < c1 - c0:
                trail[row, col] = False
        apart = (ndimage.distance_transform_edt(trail) * res if not trail.all()
                 else np.full(free.shape, np.inf))
        ys = origin + (np.arange(r0, r1) + 0.5) * res
        xs = origin + (np.arange(c0, c1) + 0.5) * res
        for when, gx, gy in self._given_up:
            if observation.stamp_ns - when < GIVEN_UP_NS or self._given_up_for_good(gx, gy):
                near = (np.abs(ys - gy) <= w.given_up_m)[:, None] & (
                    np.abs(xs - gx) <= w.given_up_m)[None, :]
                ok &= ~near
        cap = w.apart_cap_m if self._kept else w.max_m
        weight = np.where(ok & (apart > w.trail_m), np.minimum(apart, cap) - w.trail_m,
                          0.0) ** w.trail_power
        if self._kept:
            weight = weight * np.exp(-np.where(ok, travel.distance, 0.0) / w.travel_scale_m)
        unknown = ~(free | grid.occupied_cells[r0:r1, c0:c1])
        if self._kept:  # the map's frontier: what lies behind walls is unknown too
            unknown = frontier_cells(free, grid.occupied_cells[r0:r1, c0:c1])
            if w.open_min_m2 > 0:
                unknown &= beside_open_unseen(free, grid.occupied_cells[r0:r1, c0:c1],
                                              res, w.open_min_m2)
        if unknown.any():
            weight *= np.where(ndimage.distance_transform_edt(~unknown) * res <= w.unknown_m,
                               w.unknown_gain, 1.0)
        total = float(weight.sum())
        if total <= 0:
            return None
        flat = int(self._rng.choice(weight.size, p=(weight / total).ravel()))
        row, col = divmod(flat, c1 - c0)
        goal = (origin + (c0 + col + 0.5) * res, origin + (r0 + row + 0.5) * res)
        return goal, float(travel.distance[row, col]), float(apart[row, col])


def beside_open_unseen(free: npt.NDArray[np.bool_], occupied: npt.NDArray[np.bool_],
                       resolution: float, min_m2: float) -> npt.NDArray[np.bool_]:
    """Cells with an unseen cell above, below, left or right of them that belongs to at least
    ``min_m2`` of unseen cells joined together (eight-neighbourhood; cells beyond the array's
    edge count as unseen and joined to every unseen cell on its border)."""
    unseen = np.pad(~(free | occupied), 1, constant_values=True)
    labels, count = ndimage.label(unseen, structure=np.ones((3, 3), dtype=bool))
    area = np.bincount(labels.ravel(), minlength=count + 1) * resolution ** 2
    area[0] = 0.0
    open_unseen = (area >= min_m2)[labels]
    return np.asarray(open_unseen[:-2, 1:-1] | open_unseen[2:, 1:-1]
                      | open_unseen[1:-1, :-2] | open_unseen[1:-1, 2:])


# look_sweep: a line of sight is blocked where it crosses this much of the grown obstacles (a
# wall grown by the robot's radius on each side is thicker; a door jamb's grown corner, which
# the camera sees past, is grazed by less).
SIGHT_BLOCKED_M = 0.4
# ... and fewer unseen cells than this in reach are specks (a corner of a table's shadow).
SWEEP_MIN_CELLS = 10
# The part of the view's half-angle that counts as in view for it (its edges show little).
SWEEP_MARGIN_RAD = 0.15


def look_sweep(grid: FrontierGrid, x: float, y: float, yaw: float, reach_m: float,
               half_view: float) -> float:
    """The turn on the spot at (x, y), heading ``yaw``, that brings into the camera's view
    (``half_view`` each side) every unknown cell within ``reach_m`` that borders the map's free
    space (what lies behind a wall does not) and that a line of sight reaches: signed (left
    positive), the shorter way round, at most FULL_TURN; 0 when there is none (everything in
    reach is seen, or in view already). SearchRevision.VIEW_AWARE's look-around: a full turn in the
    middle of a room seen from the doorway, or in a corridor beside a wall, shows nothing."""
    res, origin = grid.resolution, grid.origin
    r0 = max(0, math.floor((y - reach_m - origin) / res) - 1)
    r1 = min(grid.cells, math.floor((y + reach_m - origin) / res) + 2)
    c0 = max(0, math.floor((x - reach_m - origin) / res) - 1)
    c1 = min(grid.cells, math.floor((x + reach_m - origin) / res) + 2)
    if r0 >= r1 or c0 >= c1:
        return FULL_TURN
    free = np.asarray(grid.free_cells[r0:r1, c0:c1])
    unknown = ~(free | grid.occupied_cells[r0:r1, c0:c1])
    padded = np.pad(free, 1)
    beside = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
    rows, cols = np.nonzero(unknown & beside)
    cx = origin + (cols + c0 + 0.5) * res
    cy = origin + (rows + r0 + 0.5) * res
    dx, dy = cx - x, cy - y
    near = np.hypot(dx, dy) <= reach_m
    dx, dy = dx[near], dy[near]
    if dx.size < SWEEP_MIN_CELLS:
        return 0.0
    step = res / 2
    samples = max(2, math.ceil(reach_m / step))
    t = np.linspace(0.0, 1.0, samples, endpoint=False)[1:]
    px = x + dx[:, None] * t[None, :]
    py = y + dy[:, None] * t[None, :]
    pr = np.clip(np.floor((py - origin) / res).astype(np.int64), 0, grid.cells - 1)
    pc = np.clip(np.floor((px - origin) / res).astype(np.int64), 0, grid.cells - 1)
    length = np.hypot(dx, dy)
    crossed = np.asarray(grid.occupied_cells)[pr, pc].sum(axis=1) * (length / samples)
    seen = crossed < SIGHT_BLOCKED_M
    if int(seen.sum()) < SWEEP_MIN_CELLS:
        return 0.0
    bearings = np.remainder(np.arctan2(dy[seen], dx[seen]) - yaw + math.pi, 2 * math.pi) - math.pi
    half = max(0.05, half_view - SWEEP_MARGIN_RAD)
    left = float(np.max(np.remainder(bearings + half, 2 * math.pi))) - 2 * half
    right = float(np.max(np.remainder(half - bearings, 2 * math.pi))) - 2 * half
    turn = left if left <= right else -right
    if abs(turn) < SWEEP_MARGIN_RAD:
        return 0.0
    return math.copysign(min(abs(turn), FULL_TURN), turn)
