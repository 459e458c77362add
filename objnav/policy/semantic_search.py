"""Semantic Search, the paper's decision node (Figure 5).

Target in view (or remembered) → go to it. Otherwise, among the objects seen so far, head for
the one most related to the target — relatedness from the semantic model, discounted by distance
and by objects already visited; on arrival, turn around to look for better candidates; keep
re-evaluating while moving and switch when a clearly better object appears. Nothing related
seen → a random move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from objnav.messages.convert import Candidate, Decision, DecisionMode, Pose, Velocity
from objnav.planning import FastMarchingPlanner, ObstacleGrid, PlanStatus
from objnav.policy.base import Action, Observation, PolicyConfig, approach, best_of_class, steer
from objnav.policy.memory import ObjectMemory, Remembered
from objnav.policy.random_search import RandomSearch

# An object seen again within this distance of a remembered one of its class is the same.
STUCK_NS = 6_000_000_000
REPLAN_NS = 500_000_000
BLOCKED_NS = 2_000_000_000
BACK_OFF_NS = 1_000_000_000


@dataclass(frozen=True)
class SemanticWeights:
    distance_scale_m: float = 6.0  # score *= exp(-distance / scale)
    min_relatedness: float = 0.15  # less related objects are not worth a detour
    switch_margin: float = 1.25  # a new choice must beat the current one by this factor
    arrive_m: float = 0.9


class _Phase(Enum):
    EXPLORE = "explore"
    GO = "go"
    LOOK = "look"
    TARGET = "target"


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class SemanticSearch:
    def __init__(self, config: PolicyConfig, rng: np.random.Generator,
                 weights: SemanticWeights | None = None) -> None:
        self.config = config
        self.weights = weights or SemanticWeights()
        self._explorer = RandomSearch(config, rng)
        self._objects = ObjectMemory()
        self._memory = self._objects.objects
        self._phase = _Phase.EXPLORE
        self._goal: Remembered | None = None
        self._goal_score = 0.0
        self._look_turned = 0.0
        self._last_yaw: float | None = None
        self._progress: tuple[int, float] | None = None
        self._sequence = 0
        self._grid = ObstacleGrid()
        self._planner = FastMarchingPlanner(self._grid, config.robot_radius_m + 0.02)
        self._waypoint: tuple[float, float] | None = None
        self._new_path: tuple[tuple[float, float], ...] | None = None
        self._planned_at = 0
        self._planned_for: tuple[float, float] | None = None
        self._moving_since: tuple[int, float, float] | None = None
        self._backing_until: int | None = None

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
                candidates: list[tuple[float, Remembered, Candidate]]) -> Decision:
        goal = self._goal
        decision = Decision(
            stamp_ns=observation.stamp_ns, sequence=self._sequence, mode=mode,
            strategy=self.name, target=self.config.target,
            chosen_class=goal.class_name if goal else "",
            chosen_instance=goal.instance_id if goal else -1,
            chosen_score=self._goal_score if goal else 0.0,
            candidates=tuple(c for _, _, c in candidates[:10]),
            goal=Pose.from_xy_yaw(goal.x, goal.y, 0.0) if goal else None,
            reason=reason, frame_id=observation.odom.frame_id)
        self._sequence += 1
        return decision

    def _drive_to(self, observation: Observation, x: float, y: float) -> Velocity:
        """Along the fast-marching path over the obstacles seen so far (replanned every
        REPLAN_NS or when the waypoint is reached), steering round what is in view."""
        ox, oy = observation.odom.pose.position[:2]
        due = (self._waypoint is None or observation.stamp_ns - self._planned_at >= REPLAN_NS
               or math.hypot(self._waypoint[0] - ox, self._waypoint[1] - oy) < 0.2
               or self._planned_for != (x, y))
        if due:
            plan = self._planner.plan((ox, oy), (x, y), self.weights.arrive_m * 0.8)
            self._waypoint = plan.waypoint if plan.status is not PlanStatus.UNREACHABLE else (x, y)
            self._new_path = plan.path if plan.status is not PlanStatus.UNREACHABLE else None
            self._planned_at, self._planned_for = observation.stamp_ns, (x, y)
        wx, wy = self._waypoint if self._waypoint is not None else (x, y)
        bearing = _wrap(math.atan2(wy - oy, wx - ox) - observation.odom.pose.yaw)
        return steer(bearing, math.hypot(x - ox, y - oy), observation, self.config)

    def _stuck(self, observation: Observation, distance: float) -> bool:
        if self._progress is None or distance < self._progress[1] - 0.2:
            self._progress = (observation.stamp_ns, distance)
            return False
        return observation.stamp_ns - self._progress[0] > STUCK_NS

    def act(self, observation: Observation) -> Action:
        self._remember(observation)
        if observation.grid is not None:
            self._planner.grid = observation.grid
        elif observation.obstacles is not None:
            self._grid.add(observation.obstacles)
        self._new_path = None
        action = self._unstick(observation, self._decide_action(observation))
        if self._new_path is None:
            return action
        return Action(action.velocity, action.decision, self._new_path)

    def _unstick(self, observation: Observation, action: Action) -> Action:
        """Back off when forward commands have not moved the robot for a while (a door jamb
        or table corner beside the robot, out of the camera's view)."""
        x, y = observation.odom.pose.position[:2]
        if self._backing_until is not None:
            if observation.stamp_ns < self._backing_until:
                return Action(Velocity(-0.15, 0.8), action.decision)
            self._backing_until = None
            self._waypoint = None  # replan from where the robot ended up
        if action.velocity.linear <= 0:
            self._moving_since = None
            return action
        if self._moving_since is None or math.hypot(x - self._moving_since[1],
                                                    y - self._moving_since[2]) > 0.05:
            self._moving_since = (observation.stamp_ns, x, y)
        elif observation.stamp_ns - self._moving_since[0] > BLOCKED_NS:
            self._moving_since = None
            self._backing_until = observation.stamp_ns + BACK_OFF_NS
            return Action(Velocity(-0.15, 0.8), action.decision)
        return action

    def _decide_action(self, observation: Observation) -> Action:
        ox, oy = observation.odom.pose.position[:2]
        candidates = self._candidates(ox, oy)
        target = best_of_class(observation.detections, self.config.target)
        remembered_target = next((m for _, m, _ in candidates
                                  if m.class_name == self.config.target), None)
        if target is None and remembered_target is not None and self._phase is _Phase.TARGET:
            # Seen before and out of view now (turned away, hidden by a chair): keep going.
            return Action(self._drive_to(observation, remembered_target.x, remembered_target.y))
        if target is not None:  # in view: the paper's first rule
            decision = None
            if self._phase is not _Phase.TARGET:
                self._phase = _Phase.TARGET
                self._goal = next((m for _, m, _ in candidates
                                   if m.class_name == self.config.target), None)
                self._goal_score = 1.0
                decision = self._decide(observation, DecisionMode.APPROACH_TARGET,
                                        "target in view", candidates)
            remembered = next((m for _, m, _ in candidates if m.class_name == self.config.target),
                              None)
            if remembered is not None and target.position is not None and target.position[2] > 1.0:
                return Action(self._drive_to(observation, remembered.x, remembered.y), decision)
            return Action(approach(target, observation, self.config), decision)
        best = candidates[0] if candidates and candidates[0][0] > 0 else None
        if self._phase is _Phase.LOOK:
            yaw = observation.odom.pose.yaw
            if self._last_yaw is not None:
                self._look_turned += abs(_wrap(yaw - self._last_yaw))
            self._last_yaw = yaw
            if self._look_turned < 2 * math.pi - 0.3:
                return Action(Velocity(0.0, self.config.max_angular_rps * 0.7))
            self._phase = _Phase.EXPLORE
        if (best is not None and best[1].class_name != self.config.target
                and self._relatedness(best[1].class_name) < self.weights.min_relatedness):
            best = None
        if best is not None:
            score, memory, _ = best
            switch = (self._phase is not _Phase.GO or self._goal is None
                      or (memory is not self._goal and score > self._goal_score
                          * self.weights.switch_margin))
            decision = None
            if switch:
                previous = self._goal
                self._phase, self._goal, self._goal_score = _Phase.GO, memory, score
                self._progress = None
                mode = (DecisionMode.APPROACH_TARGET if memory.class_name == self.config.target
                        else DecisionMode.APPROACH_RELATED)
                reason = (f"most related object: {memory.class_name} "
                          f"(relatedness {self._relatedness(memory.class_name):.2f})"
                          if previous is None else
                          f"switch to {memory.class_name}: {score:.2f} beats "
                          f"{previous.class_name}")
                decision = self._decide(observation, mode, reason, candidates)
            goal = self._goal
            assert goal is not None
            distance = math.hypot(goal.x - ox, goal.y - oy)
            if distance < self.weights.arrive_m or self._stuck(observation, distance):
                goal.visited = True
                self._phase, self._look_turned, self._last_yaw = _Phase.LOOK, 0.0, None
                arrived = self._decide(observation, DecisionMode.LOOK_AROUND,
                                       f"at {goal.class_name}: turning around for better "
                                       "candidates" if distance < self.weights.arrive_m else
                                       f"cannot reach {goal.class_name}: looking around",
                                       candidates)
                self._goal = None
                return Action(Velocity(0.0, self.config.max_angular_rps * 0.7), arrived)
            self._goal_score = score if memory is goal else self._goal_score
            return Action(self._drive_to(observation, goal.x, goal.y), decision)
        # nothing related seen: explore randomly
        self._phase, self._goal = _Phase.EXPLORE, None
        action = self._explorer.act(observation)
        if action.decision is not None:
            action = Action(action.velocity, self._decide(
                observation, DecisionMode.RANDOM, "nothing related in view: " +
                action.decision.reason, candidates))
        return action
