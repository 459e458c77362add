"""Semantic-frontier search (beyond the paper): the decision node's choice among related
objects, with the random fallback replaced by frontier exploration.

Candidates are the frontiers of the passable grid (the brain's map when it hands the policy one,
else the map grown from depth, objnav.policy.exploration.DepthMap) and the remembered objects
related to the target. A frontier is worth ``frontier_base`` plus what the related objects seen
near it promise (relatedness, discounted by their distance from it) plus what the room type they
suggest promises (the model's room table: which classes a room of each type shows, and how often
the target), scaled down for small frontiers; an object is worth its relatedness; either is
discounted by the robot's geodesic travel distance to it (fast marching over the map) and
(SearchRevision.PROGRESS_AWARE) the travel forgone while turning to face it. The best is the goal until one
beats it by the switch margin; frontiers are driven to until they are seen past, objects until
reached (then they and what stands beside them count as visited), either given up when the robot
gets no nearer for a while (SearchRevision.PROGRESS_AWARE: in a straight line, along the path, or by a
frontier receding before it). The robot looks round once at the start, so that the first choice
is made on the whole surroundings. The target, seen or remembered, is approached as by the
decision node. Random moves only when the map offers nothing at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from objnav.mapping.grid import MapGrid
from objnav.messages.convert import Candidate, Decision, DecisionMode, Pose, Velocity
from objnav.planning import PlanStatus
from objnav.policy.base import Action, DecisionCount, Observation, PolicyConfig, SearchRevision
from objnav.policy.errors import PolicyError
from objnav.policy.exploration import (
    Frontier,
    FrontierGrid,
    TravelField,
    find_frontiers,
    free_side,
    in_sight,
    known_window,
    travel_field,
    window_around,
)
from objnav.policy.memory import GivenUp, ObjectMemory, Remembered
from objnav.policy.navigation import (
    CLEARANCE_M,
    Navigator,
    TargetRule,
    bearing_to,
    distance_to,
    half_fov,
    wrap,
)
from objnav.policy.random_move import RandomMoves, RandomMoveWeights
from objnav.policy.random_search import RandomSearch
from objnav.world.scene import RoomType

EVALUATE_NS = 1_000_000_000
STUCK_NS = 6_000_000_000
# Closer by this much (in a straight line; SearchRevision.PROGRESS_AWARE: or along the planned path) is
# progress toward a goal.
PROGRESS_M = 0.2
# SearchRevision.PROGRESS_AWARE: a frontier goal that moved this far since the last progress while the robot
# moved this far too receded before it (the map grew as it drove): progress, measured afresh to
# where the goal is now. Both are asked for: a goal that jumps with the map's noise while the
# robot stands still is no progress.
RECEDED_M = 0.3
# A goal is given up as unreachable when this many plans in a row found no path to it.
UNREACHABLE_PLANS = 3
GIVEN_UP_NS = 60_000_000_000
# SearchRevision.VIEW_AWARE: a frontier in view this long from within FrontierWeights.seen_m that is
# still a frontier cannot be seen past from here (the map takes a few frames to show it).
SEEN_NS = 1_500_000_000
# In view: this far inside the camera's half field of view.
IN_VIEW_MARGIN_RAD = 0.15
FRONTIER_CLASS = "frontier"
LAST_RESORT = "nearest frontier"
# Added to a class's share of a room type's images: a class never seen in a type's training
# images does not rule the type out.
ROOM_SMOOTHING = 0.02


@dataclass(frozen=True)
class FrontierWeights:
    distance_scale_m: float = 4.0  # score *= exp(-travel / scale)
    frontier_base: float = 0.3  # a frontier with nothing related near it
    near_scale_m: float = 1.5  # a related object d m from a frontier adds relatedness * exp(-d / scale)
    near_max_m: float = 3.0
    # The room a frontier opens on, told from the objects seen near it by the model's room
    # table (objnav.semantic.model.SemanticModel.rooms), adds room_weight times how likely the
    # target is in a room of that type (1 for the likeliest type). 0.5 until the prior for
    # rooms not yet told (unseen_room_prior) made the term tell rooms apart; swept with it.
    # 2 gained on the tuning apartments (SPL +0.022, within chance) and lost in the apartment.
    room_weight: float = 1.0
    min_relatedness: float = 0.15  # less related objects are not worth a detour
    # A related object's worth scales by 1 - object_room_weight * (1 - how likely the target is
    # in the room it stands in, told as for frontiers; 1 for the likeliest type): a book or a
    # tv is related to a cup, but a detour to one in a bedroom (where the training apartments
    # seldom put a cup) shows little. Off: on the tuning apartments (generated 4000-4002, two
    # starts a target) SPL went 0.604 -> 0.654 at 1 and in the apartment 0.612 -> 0.621, but on
    # the evaluation apartments (generated 3000-3007) 0.664 -> 0.632, the mouse's searches
    # longest (113 -> 131 s).
    object_room_weight: float = 0.0
    # A related object detected from within this distance (m) counts as looked at: a target
    # beside it would have been in view too (0: off, only objects reached or beside one
    # reached count). Off: on the tuning apartments (generated 4000-4002, three starts a
    # target) SPL went 0.637 -> 0.688 at 2 m, but in the apartment 0.612 -> 0.612 and on the
    # evaluation apartments 0.664 -> 0.641: the detours it cuts are what showed the doorway
    # to the room the target was in (the apartment's mouse from the bedroom, 54.9 -> 132.9 s).
    looked_from_m: float = 0.0
    # A frontier with no object seen near it opens on a room of unknown type: with this on, its
    # room term is the target's likelihood averaged over the room types (what an unseen room
    # promises), not 0, so that a frontier of a room told to be of the wrong type (a kitchen,
    # for a keyboard) is worth less than one of a room not yet told; a corridor, which leads
    # to rooms not yet told, promises at least as much. Before it (false), an unseen room
    # promised what a room of the least likely type did: nothing.
    unseen_room_prior: bool = True
    # An object is near a frontier when the walk to it from the frontier's goal (fast marching
    # over the map's cells that are not occupied, to the first free point on the object's line
    # of sight to where it was seen from) is at most near_max_m, not the straight line: the
    # objects behind a wall (an office's bookshelf behind a bedroom's wall) no longer tell the
    # room a frontier opens on, nor promise what is related to them. Off: the room reading got
    # truer (on the apartment's logs 90 rooms told wrong where there were 137), but SPL went
    # 0.626 -> 0.658 on the tuning apartments (generated 4000-4007), 0.657 -> 0.643 in the
    # apartment and 0.710 -> 0.706 on the evaluation apartments (generated 3000-3007).
    near_by_walk: bool = False
    switch_margin: float = 1.25  # a new choice must beat the current one by this factor
    object_arrive_m: float = 0.9
    looked_at_m: float = 1.2  # objects this close to one reached count as visited with it
    # Turn a full circle at each object reached, as the decision node does. Off by default: the
    # map shows where to look next, the target stands by the related object it was found
    # beside (in view on the way there), and every turn adds the wheel odometry's heading
    # error (2 % of the angle turned) to the map grown on it.
    look_at_objects: bool = False
    frontier_arrive_m: float = 0.5
    min_frontier_cells: int = 6
    # A goal given up (reached and still a frontier, unreachable, no progress) rules out
    # frontiers within this distance of it.
    given_up_m: float = 0.8
    # SearchRevision.GIVEN_UP_KEPT: this many goals given up near a place rule it out for good.
    given_up_for_good: int = 2
    # SearchRevision.VIEW_AWARE: a frontier's worth scales down with the unseen area it opens on
    # (within gain_radius_m of it, joined to it by unseen cells) below gain_full_m2: the gaps
    # behind table legs and chairs, with little behind them, no longer draw the robot round a
    # room it has seen (on the SLAM map most frontiers opened on 5-14 m², such a gap on 0.03).
    gain_radius_m: float = 2.5
    gain_full_m2: float = 1.0
    # SearchRevision.VIEW_AWARE: a frontier goal within reach_m and in a straight line of sight is
    # turned to before driving on (the camera clears it from afar, a frontier is cleared by
    # seeing it, not by standing on it); one in view for SEEN_NS from within seen_m that is
    # still there is given up as seen (what lies behind it is hidden from here).
    reach_m: float = 2.5
    seen_m: float = 1.5
    # SearchRevision.PROGRESS_AWARE: a candidate costs, on top of its travel, the travel the robot forgoes
    # while it turns in place to face it (|bearing| / max_angular_rps * max_linear_mps, times
    # this): a goal behind the robot costs up to 0.45 m more than one ahead, so that of two
    # frontiers of like worth the one ahead is driven to (a third of the goals in the last
    # protocol lay more than 90 degrees behind the robot).
    turn_weight: float = 1.0

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if isinstance(value, bool):
                continue
            # Scales and distances divide or bound: zero or less, NaN or inf make no search.
            positive = name not in ("frontier_base", "room_weight", "min_relatedness",
                                    "turn_weight", "object_room_weight", "looked_from_m")
            if not math.isfinite(value) or value < 0 or (positive and value == 0):
                raise PolicyError(f"frontier weight {name} must be a finite number "
                                  f"{'above' if positive else 'at least'} 0, got {value}")
        if self.object_room_weight > 1:
            raise PolicyError("frontier weight object_room_weight must be at most 1 (a share), "
                              f"got {self.object_room_weight}")


class _Kind(Enum):
    FRONTIER = "frontier"
    OBJECT = "object"


@dataclass
class _Goal:
    kind: _Kind
    x: float
    y: float
    score: float
    label: str
    memory: Remembered | None = None
    blind: bool = False  # chosen with no path on the map: not given up for that
    # Its travel distance (m) on the map at the latest candidates: what progress along the path
    # brings down (inf where unknown).
    travel: float = math.inf


@dataclass
class _Progress:
    """SearchRevision.PROGRESS_AWARE: the last progress toward the goal: when, the straight distance and the
    planned path's cost to it then (inf: no plan), and where the goal and the robot were."""

    stamp_ns: int
    distance: float
    cost: float
    goal: tuple[float, float]
    here: tuple[float, float]


@dataclass
class _Viewing:
    """SearchRevision.VIEW_AWARE: a frontier goal looked at: whether it has been in view since it was
    chosen, for how long from within seen_m (steps in view, added up), and the latest step."""

    goal: _Goal
    stamp_ns: int
    looked: bool = False
    in_view_ns: int = 0


class _Phase(Enum):
    LOOK = "look"
    GO = "go"
    TARGET = "target"
    WANDER = "wander"


class SemanticFrontierSearch:
    def __init__(self, config: PolicyConfig, rng: np.random.Generator,
                 weights: FrontierWeights | None = None) -> None:
        self.config = config
        self.weights = weights or config.frontier_weights or FrontierWeights()
        self._navigator = Navigator(config)
        self._memory = ObjectMemory()
        self._target = TargetRule(config, self._navigator)
        self._wanderer = RandomSearch(config, rng)
        # SearchRevision.GIVEN_UP_KEPT: with no frontier left to try, the decision node's random
        # move on the map (goals drawn away from the trail, toward the map's frontier) instead of
        # the turn-and-drive move, which mostly kept the robot in the room it was in.
        self._moves = (RandomMoves(config, rng, self._navigator, RandomMoveWeights(look_first=False))
                       if config.search_revision >= SearchRevision.GIVEN_UP_KEPT else None)
        self._phase = _Phase.LOOK
        self._look_turned = 0.0
        self._last_yaw: float | None = None
        self._looked_at_start = False
        self._goal: _Goal | None = None
        self._evaluated_at: int | None = None
        self._progress: tuple[int, float] | None = None
        self._path_progress: _Progress | None = None  # SearchRevision.PROGRESS_AWARE's, instead
        # SearchRevision.PROGRESS_AWARE: no progress measured along the path too, turns cost travel.
        self._progress_aware = config.search_revision >= SearchRevision.PROGRESS_AWARE
        self._given_up = GivenUp(
            self.weights.given_up_m, GIVEN_UP_NS,
            self.weights.given_up_for_good
            if config.search_revision >= SearchRevision.GIVEN_UP_KEPT else 0)
        self._travel: TravelField | None = None  # the latest candidates' travel field
        self._unreachable = 0
        self._here = (0.0, 0.0)
        self._yaw = 0.0
        self._decisions = DecisionCount()
        # The target's share of images per room type, scaled so that its likeliest type is 1.
        rooms = config.model.rooms if config.model is not None else {}
        likeliest = max((shares.get(config.target, 0.0) for shares in rooms.values()), default=0.0)
        self._rooms = rooms if likeliest > 0 else {}
        self._target_in_room = {place: shares.get(config.target, 0.0) / likeliest
                                for place, shares in self._rooms.items()} if likeliest > 0 else {}
        # What a room not yet told promises: the target's likelihood averaged over the types.
        self._unseen_room = (sum(self._target_in_room.values()) / len(self._target_in_room)
                             if self._target_in_room else 0.0)
        if self.weights.unseen_room_prior and RoomType.CORRIDOR.value in self._target_in_room:
            # A corridor leads to rooms not yet told: a frontier in one promises what they do.
            corridor = self._target_in_room[RoomType.CORRIDOR.value]
            self._target_in_room[RoomType.CORRIDOR.value] = max(corridor, self._unseen_room)
        self._rooms_near: dict[tuple[float, float], tuple[str, float]] = {}
        self._view_aware = config.search_revision >= SearchRevision.VIEW_AWARE
        self._grid: FrontierGrid | None = None  # the latest step's
        # SearchRevision.VIEW_AWARE: the frontier goal being looked at (_Viewing).
        self._view: _Viewing | None = None

    @property
    def name(self) -> str:
        return "semantic-frontier"

    # --- scoring ------------------------------------------------------------------------------

    def _relatedness(self, name: str) -> float:
        model = self.config.model
        if model is None or name not in model.classes or self.config.target not in model.classes:
            return 0.0
        return model.relatedness(self.config.target, name)

    def _related_objects(self) -> list[tuple[Remembered, float]]:
        related = [(m, self._relatedness(m.class_name)) for m in self._memory.objects
                   if m.class_name != self.config.target]
        return [(m, r) for m, r in related if r >= self.weights.min_relatedness]

    def _ruled_out(self, stamp_ns: int, x: float, y: float) -> bool:
        """Near a goal given up lately (the map changes: a door may turn out open after all),
        or (SearchRevision.GIVEN_UP_KEPT) given up there given_up_for_good times."""
        return self._given_up.ruled_out(stamp_ns, x, y)

    def candidates(self, observation: Observation,
                   grid: FrontierGrid) -> list[tuple[float, _Goal, Candidate]]:
        """Every frontier and related, unvisited object with its score, best first."""
        w = self.weights
        ox, oy = observation.odom.pose.position[:2]
        self._here = (ox, oy)
        self._yaw = observation.odom.pose.yaw
        window = known_window(grid)
        if window is None:
            return []
        travel = travel_field(grid, (ox, oy), window, self.config.robot_radius_m + 0.05,
                              CLEARANCE_M)
        self._travel = travel
        related = self._related_objects()
        self._rooms_near = {}
        scored: list[tuple[float, _Goal, Candidate]] = []
        frontiers = find_frontiers(grid, w.min_frontier_cells, window,
                                   w.gain_radius_m if self._view_aware else None)
        for index, frontier in enumerate(frontiers):
            scored.extend(self._frontier_candidate(observation.stamp_ns, index, frontier, travel,
                                                   related, grid))
        for memory, relatedness in related:
            if memory.visited or memory.nearest_seen_m <= w.looked_from_m:
                continue
            distance = travel.nearest_within(memory.x, memory.y, w.object_arrive_m)
            if not math.isfinite(distance):
                continue
            worth = relatedness
            if w.object_room_weight > 0:
                room, room_value = self._room_of((memory.x, memory.y))
                if room:
                    worth *= 1.0 - w.object_room_weight * (1.0 - min(1.0, room_value))
            score = worth * math.exp(-(distance + self._turn_m(memory.x, memory.y))
                                     / w.distance_scale_m)
            goal = _Goal(_Kind.OBJECT, memory.x, memory.y, score, memory.class_name, memory,
                         travel=distance)
            scored.append((score, goal, Candidate(memory.class_name, relatedness, score, distance,
                                                  (memory.x, memory.y, 0.0), memory.instance_id)))
        if not scored:
            # Nothing reachable on the map: a map grown from drifting odometry closes doors that
            # are open. Drive at the frontiers as the crow flies (the planner then steers round
            # what is in view, and looking through the doorway clears it).
            for index, frontier in enumerate(frontiers):
                scored.extend(self._frontier_candidate(observation.stamp_ns, index, frontier,
                                                       None, related, grid))
        return sorted(scored, key=lambda s: (-s[0], s[1].kind.value, s[1].x, s[1].y))

    def _frontier_candidate(self, stamp_ns: int, index: int, frontier: Frontier,
                            travel: TravelField | None, related: list[tuple[Remembered, float]],
                            grid: FrontierGrid) -> list[tuple[float, _Goal, Candidate]]:
        """The frontier as a candidate; with ``travel`` None, at twice its straight distance."""
        w = self.weights
        gx, gy = frontier.goal
        if self._ruled_out(stamp_ns, gx, gy):
            return []
        if travel is None:
            distance = 2 * math.hypot(gx - self._here[0], gy - self._here[1])
        else:
            distance = travel.at_cell(*frontier.goal_cell)
        if not math.isfinite(distance):
            return []
        promise, near = 0.0, ""
        walks = self._walk_to_objects(grid, frontier) if w.near_by_walk else None
        for memory, relatedness in related:
            if walks is None:
                apart = math.hypot(memory.x - frontier.centroid[0], memory.y - frontier.centroid[1])
            else:
                apart = walks.get(id(memory), math.inf)
            value = relatedness * math.exp(-apart / w.near_scale_m) if apart <= w.near_max_m else 0.0
            if value > promise:
                promise, near = value, memory.class_name
        if walks is None:
            room, room_value = self._room_of(frontier.centroid)
        else:
            room, room_value = self._room_told(
                frontier.centroid, {m.class_name for m in self._memory.objects
                                    if walks.get(id(m), math.inf) <= w.near_max_m})
        size = min(1.0, math.sqrt(frontier.cells / 20))
        if self._view_aware:
            size *= min(1.0, frontier.gain_m2 / w.gain_full_m2)
        value = (w.frontier_base + promise + w.room_weight * room_value) * size
        score = value * math.exp(-(distance + self._turn_m(gx, gy)) / w.distance_scale_m)
        label = f"frontier near {near}" if near else FRONTIER_CLASS
        if room:
            label += f" ({room}?)"
        goal = _Goal(_Kind.FRONTIER, gx, gy, score, label, blind=travel is None,
                     travel=distance)
        return [(score, goal, Candidate(label, value, score, distance, (gx, gy, 0.0), index))]

    def _walk_to_objects(self, grid: FrontierGrid, frontier: Frontier) -> dict[int, float]:
        """FrontierWeights.near_by_walk: the walk (m) from the frontier's goal to every object
        remembered within near_max_m of it in a straight line, keyed by the object's id(); an
        object walled off within that reach is left out."""
        reach = self.weights.near_max_m
        gx, gy = frontier.goal
        near = [m for m in self._memory.objects
                if m.class_name != self.config.target and math.hypot(m.x - gx, m.y - gy) <= reach]
        if not near:
            return {}
        field = travel_field(grid, frontier.goal, window_around(grid, frontier.goal, reach),
                             clear_radius_m=grid.resolution)
        walks: dict[int, float] = {}
        for memory in near:
            where = (memory.x, memory.y)
            side = free_side(grid, where, memory.seen_from or frontier.goal)
            walk = field.at(*side) + math.dist(side, where)
            if walk <= reach:
                walks[id(memory)] = walk
        return walks

    def _turn_m(self, x: float, y: float) -> float:
        """SearchRevision.PROGRESS_AWARE: the travel (m) forgone while turning in place to face (x, y) from
        the robot's heading at the latest candidates (0 before the revision)."""
        if not self._progress_aware:
            return 0.0
        bearing = wrap(math.atan2(y - self._here[1], x - self._here[0]) - self._yaw)
        return (self.weights.turn_weight * abs(bearing) / self.config.max_angular_rps
                * self.config.max_linear_mps)

    def _room_of(self, where: tuple[float, float]) -> tuple[str, float]:
        """The likeliest room type round ``where`` given the objects remembered within
        near_max_m of it (naive Bayes over the model's room table, uniform prior), and the
        target's expected likelihood there; ("", 0) without a table or objects (with no objects
        and FrontierWeights.unseen_room_prior, "" and the likelihood averaged over the types)."""
        near = {m.class_name for m in self._memory.objects
                if math.hypot(m.x - where[0], m.y - where[1]) <= self.weights.near_max_m}
        return self._room_told(where, near)

    def _room_told(self, where: tuple[float, float], near: set[str]) -> tuple[str, float]:
        """_room_of's reading from the classes ``near`` (the target's own left out), cached
        for ``where`` until the next candidates."""
        if where in self._rooms_near:
            return self._rooms_near[where]
        near = near - {self.config.target}
        result = ("", 0.0)
        if self._rooms and not near and self.weights.unseen_room_prior:
            result = ("", self._unseen_room)
        elif self._rooms and near:
            logs = {place: sum(math.log(min(1.0, shares.get(name, 0.0) + ROOM_SMOOTHING))
                               for name in sorted(near))
                    for place, shares in self._rooms.items()}
            top = max(logs.values())
            weights = {place: math.exp(v - top) for place, v in logs.items()}
            total = sum(weights.values())
            likeliest = max(sorted(weights), key=lambda place: weights[place])
            expected = sum(weights[p] / total * self._target_in_room[p] for p in weights)
            result = (likeliest, expected)
        self._rooms_near[where] = result
        return result

    # --- decisions ----------------------------------------------------------------------------

    def _decide(self, observation: Observation, mode: DecisionMode, reason: str,
                candidates: list[tuple[float, _Goal, Candidate]]) -> Decision:
        goal = self._goal
        memory = goal.memory if goal else None
        decision = Decision(
            stamp_ns=observation.stamp_ns, sequence=self._decisions.take(), mode=mode,
            strategy=self.name, target=self.config.target,
            chosen_class=goal.label if goal else "",
            chosen_instance=memory.instance_id if memory else -1,
            chosen_score=goal.score if goal else 0.0,
            candidates=tuple(c for _, _, c in candidates[:10]),
            goal=Pose.from_xy_yaw(goal.x, goal.y, 0.0) if goal else None,
            reason=reason, frame_id=observation.odom.frame_id)
        return decision

    def act(self, observation: Observation) -> Action:
        self._navigator.observe(observation)
        self._memory.remember(observation)
        if self._moves is not None:
            self._moves.note_position(observation)
        action = self._choose(observation)
        velocity = self._navigator.unstick(observation, action.velocity)
        return Action(velocity, action.decision, self._navigator.path)

    def _choose(self, observation: Observation) -> Action:
        found = self._target.act(observation, self._memory)
        if found is not None:
            decision = None
            if found.reason is not None:
                self._phase = _Phase.TARGET
                ox, oy = observation.odom.pose.position[:2]
                remembered = self._memory.nearest(self.config.target, ox, oy)
                self._goal = None if remembered is None else _Goal(
                    _Kind.OBJECT, remembered.x, remembered.y, 1.0, self.config.target, remembered)
            if found.reason is not None or found.note is not None:
                decision = self._decide(observation, DecisionMode.APPROACH_TARGET, found.summary,
                                        [])
            return Action(found.velocity, decision)
        if self._phase is _Phase.LOOK:
            looking = self._look(observation)
            if looking is not None:
                return looking
        # The brain's map when it gives one (in the SLAM frame), else the one grown from depth.
        grid: FrontierGrid = (observation.grid if isinstance(observation.grid, MapGrid)
                              else self._navigator.depth_map)
        self._grid = grid
        decision = None
        if self._evaluated_at is None or observation.stamp_ns - self._evaluated_at >= EVALUATE_NS:
            self._evaluated_at = observation.stamp_ns
            decision = self._choose_goal(observation, self.candidates(observation, grid))
        if self._goal is None and self.config.search_revision >= SearchRevision.SIDES_FIRST:
            decision = self._last_resort(observation, grid) or decision
        if self._goal is None:  # the map may be wrong somewhere: random moves until it changes
            return self._wander(observation, "no frontier or related object left", decision)
        return self._go(observation, self._goal, decision)

    def _last_resort(self, observation: Observation, grid: FrontierGrid) -> Decision | None:
        """No candidate left (the frontiers given up, too small, off the map's reach): the
        nearest frontier of any size, as the crow flies, those not given up lately first and
        never the one given up last (SearchRevision.SIDES_FIRST; before it, random moves).
        SearchRevision.GIVEN_UP_KEPT: those given up fewest times first, and the nearest by
        travel on the map where it reaches them (else at twice the straight distance)."""
        window = known_window(grid)
        frontiers = find_frontiers(grid, 1, window) if window is not None else []
        ox, oy = observation.odom.pose.position[:2]
        places = self._given_up.places
        last = places[-1][1:] if places else None
        kept = self.config.search_revision >= SearchRevision.GIVEN_UP_KEPT
        options = [(self._ruled_out(observation.stamp_ns, *f.goal),
                    self._given_up.times(*f.goal) if kept else 0,
                    self._last_resort_distance(f, ox, oy) if kept
                    else math.hypot(f.goal[0] - ox, f.goal[1] - oy), f.goal) for f in frontiers
                   if last is None or math.dist(f.goal, last) >= self.weights.given_up_m]
        if not options:
            return None
        _, _, distance, (gx, gy) = min(options)
        self._goal = _Goal(_Kind.FRONTIER, gx, gy, 0.0, LAST_RESORT, blind=True)
        self._phase, self._progress, self._path_progress, self._unreachable = _Phase.GO, None, None, 0
        return self._decide(observation, DecisionMode.EXPLORE_FRONTIER,
                            f"no frontier or related object left: the {LAST_RESORT}, "
                            f"{distance:.1f} m away", [])

    def _last_resort_distance(self, frontier: Frontier, x: float, y: float) -> float:
        """Travel to ``frontier`` on the latest candidates' field, else twice the straight line."""
        travel = self._travel.at_cell(*frontier.goal_cell) if self._travel is not None else math.inf
        if math.isfinite(travel):
            return travel
        return 2 * math.hypot(frontier.goal[0] - x, frontier.goal[1] - y)

    def _look(self, observation: Observation) -> Action | None:
        """Turning a full circle (at the start, at objects reached); None once done."""
        yaw = observation.odom.pose.yaw
        decision = None
        if self._last_yaw is None and not self._looked_at_start:
            self._looked_at_start = True
            decision = self._decide(observation, DecisionMode.LOOK_AROUND,
                                    "looking around before the first choice", [])
        if self._last_yaw is not None:
            self._look_turned += abs(wrap(yaw - self._last_yaw))
        self._last_yaw = yaw
        if self._look_turned < 2 * math.pi - 0.3:
            return Action(Velocity(0.0, self.config.max_angular_rps * 0.7), decision)
        self._phase, self._goal, self._evaluated_at = _Phase.GO, None, None
        return None

    def _start_look(self) -> None:
        self._phase, self._look_turned, self._last_yaw = _Phase.LOOK, 0.0, None

    def _choose_goal(self, observation: Observation,
                     candidates: list[tuple[float, _Goal, Candidate]]) -> Decision | None:
        """Keep the current goal unless it is gone or a candidate beats it by the margin."""
        current = self._goal
        if current is not None:
            same = self._same_goal(current, candidates)
            if same is None:
                current = None
            else:
                current.score, current.x, current.y = same.score, same.x, same.y
                current.travel = same.travel
        if not candidates:
            if self._goal is None or self._goal.label != LAST_RESORT:  # kept while nothing else
                self._goal = None
            return None
        best = candidates[0][1]
        if current is not None and (best is current or best.score <= current.score
                                    * self.weights.switch_margin):
            self._goal = current
            return None
        previous = self._goal
        self._goal, self._progress, self._path_progress, self._unreachable = best, None, None, 0
        self._phase = _Phase.GO
        mode = (DecisionMode.EXPLORE_FRONTIER if best.kind is _Kind.FRONTIER
                else DecisionMode.APPROACH_RELATED)
        what = (f"{best.label} at {best.x:.1f}, {best.y:.1f}" if best.kind is _Kind.FRONTIER
                else f"most related object: {best.label} "
                     f"(relatedness {self._relatedness(best.label):.2f})")
        if previous is None:
            reason = what
        elif current is None:
            reason = f"{previous.label} is gone: {what}"
        else:
            reason = f"switch to {best.label}: {best.score:.2f} beats {previous.label}"
        return self._decide(observation, mode, reason, candidates)

    @staticmethod
    def _same_goal(goal: _Goal, candidates: list[tuple[float, _Goal, Candidate]]) -> _Goal | None:
        """The current goal among the new candidates (frontiers move as the map grows)."""
        if goal.kind is _Kind.OBJECT:
            return next((g for _, g, _ in candidates if g.memory is goal.memory), None)
        frontiers = [g for _, g, _ in candidates if g.kind is _Kind.FRONTIER]
        nearest = min(frontiers, key=lambda g: math.hypot(g.x - goal.x, g.y - goal.y), default=None)
        if nearest is None or math.hypot(nearest.x - goal.x, nearest.y - goal.y) > 1.0:
            return None
        return nearest

    def _go(self, observation: Observation, goal: _Goal, decision: Decision | None) -> Action:
        w = self.weights
        distance = distance_to(observation, goal.x, goal.y)
        arrive = w.object_arrive_m if goal.kind is _Kind.OBJECT else w.frontier_arrive_m
        reached = distance < arrive
        stuck = (self._stalled(observation, goal, distance) if self._progress_aware
                 else self._stuck(observation, distance))
        if self._navigator.status is PlanStatus.UNREACHABLE:
            self._unreachable += 1
            self._navigator.status = PlanStatus.OK  # counted once per plan
        unreachable = self._unreachable >= UNREACHABLE_PLANS and not goal.blind
        seen, turn = False, None
        if self._view_aware and goal.kind is _Kind.FRONTIER and not (reached or stuck or unreachable):
            seen, turn = self._viewing(observation, goal, distance)
        if turn is not None:
            return Action(turn, decision)
        if reached or stuck or unreachable or seen:
            self._unreachable, self._view = 0, None
            why = ("reached" if reached else "no progress" if stuck else "unreachable"
                   if unreachable else "seen and still a frontier")
            self._goal, self._evaluated_at, self._progress = None, None, None
            self._path_progress = None
            if goal.kind is _Kind.OBJECT:
                assert goal.memory is not None
                goal.memory.visited = True
                # Looking round from here shows what stands beside it as well as it.
                ox, oy = observation.odom.pose.position[:2]
                for other in self._memory.objects:
                    if math.hypot(other.x - ox, other.y - oy) < w.looked_at_m:
                        other.visited = True
                if w.look_at_objects:
                    self._start_look()
                    note = self._decide(observation, DecisionMode.LOOK_AROUND,
                                        f"{goal.label} {why}: turning around for better "
                                        "candidates", [])
                    return Action(Velocity(0.0, self.config.max_angular_rps * 0.7),
                                  decision or note)
                note = self._decide(observation, DecisionMode.APPROACH_RELATED,
                                    f"{goal.label} {why}: choosing again", [])
                return Action(Velocity(), decision or note)
            self._given_up.add(observation.stamp_ns, goal.x, goal.y)
            note = self._decide(observation, DecisionMode.EXPLORE_FRONTIER,
                                f"{goal.label} {why}: choosing again", [])
            return Action(Velocity(), decision or note)
        radius = (w.object_arrive_m if goal.kind is _Kind.OBJECT else w.frontier_arrive_m) * 0.8
        return Action(self._navigator.drive_to(observation, goal.x, goal.y, radius), decision)

    def _viewing(self, observation: Observation, goal: _Goal,
                 distance: float) -> tuple[bool, Velocity | None]:
        """SearchRevision.VIEW_AWARE, a frontier goal: whether it counts as seen (in view for SEEN_NS
        in all from within seen_m and still there), and the turn toward it when it is within
        reach and in sight and has not been in view since it was chosen (None: drive on; once
        looked at, the drive along the path is not turned away from again)."""
        w = self.weights
        stamp = observation.stamp_ns
        view = self._view
        if view is None or view.goal is not goal:
            view = self._view = _Viewing(goal, stamp)
        step, view.stamp_ns = stamp - view.stamp_ns, stamp
        here = observation.odom.pose.position[:2]
        if (distance > w.reach_m or self._grid is None
                or not in_sight(self._grid, (here[0], here[1]), (goal.x, goal.y),
                                self.config.robot_radius_m + 0.05, self.config.robot_radius_m)):
            return False, None
        bearing = bearing_to(observation, goal.x, goal.y)
        if abs(bearing) > half_fov(observation) - IN_VIEW_MARGIN_RAD:
            if view.looked:
                return False, None
            return False, Velocity(0.0, math.copysign(self.config.max_angular_rps * 0.7, bearing))
        view.looked = True
        if distance <= w.seen_m:
            view.in_view_ns += step
        return view.in_view_ns >= SEEN_NS, None

    def _stuck(self, observation: Observation, distance: float) -> bool:
        if self._progress is None or distance < self._progress[1] - PROGRESS_M:
            self._progress = (observation.stamp_ns, distance)
            return False
        return observation.stamp_ns - self._progress[0] > STUCK_NS

    def _stalled(self, observation: Observation, goal: _Goal, distance: float) -> bool:
        """SearchRevision.PROGRESS_AWARE's no progress: STUCK_NS without PROGRESS_M closer in a straight line
        or along the planned path (a path round a table need not near the goal in a straight
        line), nor the goal receding before the moving robot (RECEDED_M). Before, only the
        straight line counted, to a frontier that moved every second as the map grew: 45 of
        the last protocol's 89 goals given up for no progress were given up at full speed."""
        here = observation.odom.pose.position[:2]
        where = (float(here[0]), float(here[1]))
        cost = goal.travel
        mark = self._path_progress
        if mark is not None:
            closer = distance < mark.distance - PROGRESS_M
            along = math.isfinite(cost) and math.isfinite(mark.cost) and cost < mark.cost - PROGRESS_M
            receded = (math.dist(mark.goal, (goal.x, goal.y)) >= RECEDED_M
                       and math.dist(mark.here, where) >= RECEDED_M
                       and math.dist(where, (goal.x, goal.y)) >= math.dist(where, mark.goal))
            if not (closer or along or receded):
                if math.isfinite(cost) and not math.isfinite(mark.cost):
                    mark.cost = cost  # the first travel known since the last progress
                return observation.stamp_ns - mark.stamp_ns > STUCK_NS
        self._path_progress = _Progress(observation.stamp_ns, distance, cost, (goal.x, goal.y),
                                        where)
        return False

    def _wander(self, observation: Observation, why: str,
                decision: Decision | None = None) -> Action:
        if self._moves is not None:
            if self._phase is not _Phase.WANDER:
                self._moves.interrupt()
            velocity, move = self._moves.act(observation)
            if self._phase is not _Phase.WANDER or move is not None:
                self._phase = _Phase.WANDER
                reason = why + (": " + move.reason if move is not None else "")
                decision = self._decide(observation, DecisionMode.RANDOM, reason, [])
            return Action(velocity, decision)
        action = self._wanderer.act(observation)
        if self._phase is not _Phase.WANDER or action.decision is not None:
            self._phase = _Phase.WANDER
            reason = why + (": " + action.decision.reason if action.decision else "")
            decision = self._decide(observation, DecisionMode.RANDOM, reason, [])
        return Action(action.velocity, decision)
