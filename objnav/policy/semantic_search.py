"""Semantic Search, the paper's decision node (Figure 5).

Target in view (or remembered) → go to it. Otherwise, among the objects seen so far, head for
the one most related to the target — relatedness from the semantic model, discounted by distance
and by objects already visited; on arrival, turn around to look for better candidates; keep
re-evaluating while moving and switch when a clearly better object appears. Nothing related
seen → a random move: a turn on the spot first, then to places drawn at random from the map's
free space away from where the robot has been (objnav.policy.random_move).

Since SearchRevision.VIEW_AWARE the turns take no longer than what they can show: a turn on arrival
(at an object or a random move's goal) goes the shorter way round and only as far as brings the
unseen space within reach into view, and there is none where everything there is seen
(random_move.look_sweep); the random moves' first turn is left out after a turn at an object.
Since SearchRevision.PROGRESS_AWARE a look-around is finished before the decision node chooses (the
target still ends it): the episode's first turn is made even with a related object in view, and
the random moves' turns at their goals are not cut short by the first related object in view,
so that the choice is made among everything the turn shows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from objnav.mapping.grid import MapGrid
from objnav.messages.convert import Candidate, Decision, DecisionMode, Pose, Velocity
from objnav.planning import PlanStatus
from objnav.policy.base import Action, DecisionCount, Observation, PolicyConfig, SearchRevision
from objnav.policy.errors import PolicyError
from objnav.policy.exploration import FrontierGrid
from objnav.policy.memory import ObjectMemory, Remembered
from objnav.policy.navigation import Navigator, TargetRule, half_fov, wrap
from objnav.policy.random_move import FULL_TURN, MoveKind, RandomMoves, RandomMoveWeights, look_sweep

STUCK_NS = 6_000_000_000
# SearchRevision.SIDES_FIRST: an object the planner finds no path to this many times in a row is
# given up (it was driven at until STUCK_NS without progress before).
UNREACHABLE_PLANS = 3


@dataclass(frozen=True)
class SemanticWeights:
    distance_scale_m: float = 6.0  # score *= exp(-distance / scale)
    min_relatedness: float = 0.15  # less related objects are not worth a detour
    switch_margin: float = 1.25  # a new choice must beat the current one by this factor
    arrive_m: float = 0.9
    # SearchRevision.SIDES_FIRST: objects this close to one reached count as visited with it
    # (the turn there shows them too: not each worth a detour and a turn of its own).
    looked_at_m: float = 1.2
    # SearchRevision.VIEW_AWARE: the turn at an object reached brings into view the unseen cells within
    # this distance (the map's range: what a turn there can add), the shorter way round, and no
    # farther (objnav.policy.random_move.look_sweep); none where everything in it is seen.
    look_reach_m: float = 3.5
    random_move: RandomMoveWeights = field(default_factory=RandomMoveWeights)

    def __post_init__(self) -> None:
        for name in ("distance_scale_m", "switch_margin", "arrive_m", "look_reach_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise PolicyError(f"semantic weight {name} must be a positive number, got {value}")
        for name in ("min_relatedness", "looked_at_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise PolicyError(f"semantic weight {name} must be a number at least 0, got {value}")


class _Phase(Enum):
    EXPLORE = "explore"
    GO = "go"
    LOOK = "look"
    TARGET = "target"


class SemanticSearch:
    def __init__(self, config: PolicyConfig, rng: np.random.Generator,
                 weights: SemanticWeights | None = None) -> None:
        self.config = config
        self.weights = weights or config.semantic_weights or SemanticWeights()
        self._navigator = Navigator(config)
        self._target = TargetRule(config, self._navigator)
        self._explorer = RandomMoves(config, rng, self._navigator, self.weights.random_move)
        self._objects = ObjectMemory()
        self._memory = self._objects.objects
        self._phase = _Phase.EXPLORE
        self._goal: Remembered | None = None
        self._goal_score = 0.0
        self._look_turned = 0.0
        self._look_angle = FULL_TURN  # of the current look, signed: left positive
        self._view_aware = config.search_revision >= SearchRevision.VIEW_AWARE
        self._finish_looks = config.search_revision >= SearchRevision.PROGRESS_AWARE
        self._last_yaw: float | None = None
        self._progress: tuple[int, float] | None = None
        self._unreachable = 0
        self._decisions = DecisionCount()

    @property
    def name(self) -> str:
        return "semantic"

    # --- memory -------------------------------------------------------------------------------

    def _remember(self, observation: Observation) -> None:
        self._objects.remember(observation)

    def _relatedness(self, name: str) -> float:
        model = self.config.model
        if model is None or name not in model.classes or self.config.target not in model.classes:
            return 0.0
        return model.relatedness(self.config.target, name)

    def _candidates(self, x: float, y: float) -> list[tuple[float, Remembered, Candidate]]:
        scored = []
        for m in self._memory:
            distance = math.hypot(m.x - x, m.y - y)
            related = 1.0 if m.class_name == self.config.target else self._relatedness(m.class_name)
            score = related * math.exp(-distance / self.weights.distance_scale_m)
            if m.visited and m.class_name != self.config.target:
                score = 0.0
            scored.append((score, m, Candidate(m.class_name, related, score, distance,
                                               (m.x, m.y, 0.0), m.instance_id, m.visited)))
        return sorted(scored, key=lambda s: (-s[0], s[1].class_name, s[1].instance_id))

    # --- decisions ----------------------------------------------------------------------------

    def _decide(self, observation: Observation, mode: DecisionMode, reason: str,
                candidates: list[tuple[float, Remembered, Candidate]],
                place: tuple[float, float] | None = None) -> Decision:
        """The decision record; ``place`` is the goal of a random move (no object chosen)."""
        goal = self._goal
        decision = Decision(
            stamp_ns=observation.stamp_ns, sequence=self._decisions.take(), mode=mode,
            strategy=self.name, target=self.config.target,
            chosen_class=goal.class_name if goal else "",
            chosen_instance=goal.instance_id if goal else -1,
            chosen_score=self._goal_score if goal else 0.0,
            candidates=tuple(c for _, _, c in candidates[:10]),
            goal=(Pose.from_xy_yaw(goal.x, goal.y, 0.0) if goal else
                  Pose.from_xy_yaw(*place, 0.0) if place else None),
            reason=reason, frame_id=observation.odom.frame_id)
        return decision

    def _arrival_look(self, observation: Observation) -> float:
        """The turn at an object reached (rad, signed; 0: none): the paper's full turn before
        SearchRevision.VIEW_AWARE; since, as far as the unseen within look_reach_m needs."""
        if not self._view_aware:
            return FULL_TURN
        grid: FrontierGrid = (observation.grid if isinstance(observation.grid, MapGrid)
                              else self._navigator.depth_map)
        (x, y, _), yaw = observation.odom.pose.position, observation.odom.pose.yaw
        return look_sweep(grid, x, y, yaw, self.weights.look_reach_m, half_fov(observation))

    def _stuck(self, observation: Observation, distance: float) -> bool:
        if self._progress is None or distance < self._progress[1] - 0.2:
            self._progress = (observation.stamp_ns, distance)
            return False
        return observation.stamp_ns - self._progress[0] > STUCK_NS

    def _unreachable_again(self) -> bool:
        """SearchRevision.SIDES_FIRST: the latest plans to the goal found no path
        UNREACHABLE_PLANS times in a row."""
        if self.config.search_revision < SearchRevision.SIDES_FIRST:
            return False
        navigator = self._navigator
        if navigator.status is PlanStatus.UNREACHABLE:
            self._unreachable += 1
            navigator.status = PlanStatus.OK  # counted once per plan
        return self._unreachable >= UNREACHABLE_PLANS

    def act(self, observation: Observation) -> Action:
        self._navigator.observe(observation)
        self._remember(observation)
        self._explorer.note_position(observation)
        action = self._decide_action(observation)
        velocity = self._navigator.unstick(observation, action.velocity)
        return Action(velocity, action.decision, self._navigator.path)

    def _decide_action(self, observation: Observation) -> Action:
        ox, oy = observation.odom.pose.position[:2]
        candidates = self._candidates(ox, oy)
        found = self._target.act(observation, self._objects)
        if found is not None:  # in view or seen before: the paper's first rule
            decision = None
            if found.reason is not None:
                self._phase, self._goal_score = _Phase.TARGET, 1.0
                self._goal = self._objects.nearest(self.config.target, ox, oy)
                self._explorer.interrupt()
            if found.reason is not None or found.note is not None:
                decision = self._decide(observation, DecisionMode.APPROACH_TARGET,
                                        found.summary, candidates)
            return Action(found.velocity, decision)
        if self._phase is _Phase.LOOK:
            yaw = observation.odom.pose.yaw
            if self._last_yaw is not None:
                self._look_turned += abs(wrap(yaw - self._last_yaw))
            self._last_yaw = yaw
            if self._look_turned < abs(self._look_angle):
                return Action(Velocity(0.0, math.copysign(self.config.max_angular_rps * 0.7,
                                                          self._look_angle)))
            self._phase = _Phase.EXPLORE
            self._explorer.looked_around()
        if self._finish_looks and self._phase is _Phase.EXPLORE:
            looking = self._look_first(observation, candidates)
            if looking is not None:
                return looking
        best = candidates[0] if candidates and candidates[0][0] > 0 else None
        if (best is not None and best[1].class_name != self.config.target
                and self._relatedness(best[1].class_name) < self.weights.min_relatedness):
            best = None
        if best is not None:
            return self._go(observation, best, candidates)
        # nothing related seen: a random move
        if self._phase is not _Phase.EXPLORE:
            self._phase, self._goal = _Phase.EXPLORE, None
            self._explorer.interrupt()
        velocity, move = self._explorer.act(observation)
        if move is None:
            return Action(velocity)
        mode = DecisionMode.LOOK_AROUND if move.kind is MoveKind.LOOK else DecisionMode.RANDOM
        return Action(velocity, self._decide(observation, mode,
                                             "nothing related in view: " + move.reason,
                                             candidates, move.goal))

    def _look_first(self, observation: Observation,
                    candidates: list[tuple[float, Remembered, Candidate]]) -> Action | None:
        """SearchRevision.PROGRESS_AWARE: the random moves' look-arounds (the first turn of the episode,
        the turns at their goals) are finished before a related object is chosen, the start's
        even with one in view; None once there is none to make. Cut short by the first object
        of any relatedness in view, the start's turn left the robot heading for a cup (0.16 to
        a keyboard) with the keyboard itself, or a laptop, just behind it."""
        velocity = self._explorer.look_step(observation)
        if velocity is not None:
            return Action(velocity)
        if self._explorer.looked:
            return None
        velocity, move = self._explorer.act(observation)  # the first move: the start's turn
        if move is None:
            return Action(velocity)
        return Action(velocity, self._decide(observation, DecisionMode.LOOK_AROUND,
                                             "looking around first", candidates, move.goal))

    def _go(self, observation: Observation, best: tuple[float, Remembered, Candidate],
            candidates: list[tuple[float, Remembered, Candidate]]) -> Action:
        """Toward the most related object; switching when another beats it by the margin;
        turning round on arrival."""
        ox, oy = observation.odom.pose.position[:2]
        score, memory, _ = best
        switch = (self._phase is not _Phase.GO or self._goal is None
                  or (memory is not self._goal and score > self._goal_score
                      * self.weights.switch_margin))
        decision = None
        if switch:
            previous = self._goal if self._phase is _Phase.GO else None
            self._phase, self._goal, self._goal_score = _Phase.GO, memory, score
            self._progress, self._unreachable = None, 0
            self._explorer.interrupt()
            reason = (f"most related object: {memory.class_name} "
                      f"(relatedness {self._relatedness(memory.class_name):.2f})"
                      if previous is None else
                      f"switch to {memory.class_name}: {score:.2f} beats {previous.class_name}")
            decision = self._decide(observation, DecisionMode.APPROACH_RELATED, reason, candidates)
        goal = self._goal
        assert goal is not None
        distance = math.hypot(goal.x - ox, goal.y - oy)
        if (distance < self.weights.arrive_m or self._unreachable_again()
                or self._stuck(observation, distance)):
            goal.visited = True
            arrived_at = distance < self.weights.arrive_m
            if self.config.search_revision >= SearchRevision.SIDES_FIRST:
                if not arrived_at:  # it got nowhere new: nothing to look round at
                    self._phase, self._goal = _Phase.EXPLORE, None
                    return Action(Velocity(), self._decide(
                        observation, DecisionMode.APPROACH_RELATED,
                        f"cannot reach {goal.class_name}: choosing again", candidates))
                for other in self._memory:
                    if math.hypot(other.x - ox, other.y - oy) < self.weights.looked_at_m:
                        other.visited = True
            look = self._arrival_look(observation) if arrived_at else FULL_TURN
            if not look:  # everything a turn could show is seen: on to the next choice
                self._phase = _Phase.EXPLORE
                self._explorer.looked_around()
                decision = self._decide(observation, DecisionMode.APPROACH_RELATED,
                                        f"at {goal.class_name}: all in view range seen, "
                                        "choosing again", candidates)
                self._goal = None
                return Action(Velocity(), decision)
            self._phase, self._look_turned, self._last_yaw = _Phase.LOOK, 0.0, None
            self._look_angle = look
            why = (f"at {goal.class_name}: turning around for better candidates"
                   if distance < self.weights.arrive_m else
                   f"cannot reach {goal.class_name}: looking around")
            if abs(look) < FULL_TURN:
                why += f" ({math.degrees(abs(look)):.0f} degrees {'left' if look > 0 else 'right'})"
            arrived = self._decide(observation, DecisionMode.LOOK_AROUND, why, candidates)
            self._goal = None
            return Action(Velocity(0.0, math.copysign(self.config.max_angular_rps * 0.7, look)),
                          arrived)
        if memory is goal:
            self._goal_score = score
        return Action(self._navigator.drive_to(observation, goal.x, goal.y,
                                               self.weights.arrive_m * 0.8), decision)
