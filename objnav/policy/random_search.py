"""Random Search, the paper's first baseline: random moves, no prior; the target, once seen,
is approached (as by every strategy)."""

from __future__ import annotations

import math
from enum import Enum

import numpy as np

from objnav.messages.convert import Decision, DecisionMode, Velocity
from objnav.policy.base import Action, DecisionCount, Observation, PolicyConfig, approach, best_of_class

STUCK_WINDOW_NS = 1_500_000_000


class _Phase(Enum):
    TURN = "turn"
    DRIVE = "drive"
    APPROACH = "approach"


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class RandomSearch:
    def __init__(self, config: PolicyConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._phase = _Phase.TURN
        self._heading = 0.0
        self._drive_left_m = 0.0
        self._last_xy: tuple[float, float] | None = None
        self._progress_at: tuple[int, float, float] | None = None
        self._decisions = DecisionCount()
        self._started = False

    @property
    def name(self) -> str:
        return "random"

    def _decision(self, stamp_ns: int, mode: DecisionMode, reason: str, chosen: str = "",
                  instance: int = -1) -> Decision:
        decision = Decision(stamp_ns=stamp_ns, sequence=self._decisions.take(), mode=mode,
                            strategy=self.name, target=self.config.target, chosen_class=chosen,
                            chosen_instance=instance, chosen_score=1.0 if chosen else 0.0,
                            reason=reason, frame_id="odom")
        return decision

    def _new_move(self, observation: Observation, why: str) -> Decision:
        self._phase = _Phase.TURN
        self._heading = _wrap(observation.odom.pose.yaw + float(self._rng.uniform(-math.pi, math.pi)))
        self._drive_left_m = float(self._rng.uniform(0.5, 3.0))
        return self._decision(observation.stamp_ns, DecisionMode.RANDOM,
                              f"random move ({why}): turn to {math.degrees(self._heading):.0f} deg, "
                              f"then drive {self._drive_left_m:.1f} m")

    def _stuck(self, observation: Observation) -> bool:
        x, y = observation.odom.pose.position[:2]
        if self._progress_at is None or math.hypot(x - self._progress_at[1],
                                                   y - self._progress_at[2]) > 0.05:
            self._progress_at = (observation.stamp_ns, x, y)
            return False
        return observation.stamp_ns - self._progress_at[0] > STUCK_WINDOW_NS

    def act(self, observation: Observation) -> Action:
        config = self.config
        decision = None
        target = best_of_class(observation.detections, config.target)
        if target is not None:
            if self._phase is not _Phase.APPROACH:
                self._phase = _Phase.APPROACH
                decision = self._decision(observation.stamp_ns, DecisionMode.APPROACH_TARGET,
                                          "target in view", target.class_name,
                                          int(target.instance_id or -1))
            return Action(approach(target, observation, config), decision)
        if self._phase is _Phase.APPROACH or not self._started:
            self._started = True
            decision = self._new_move(observation, "start" if self._decisions.made == 0 else "target lost")
        x, y = observation.odom.pose.position[:2]
        if self._phase is _Phase.TURN:
            error = _wrap(self._heading - observation.odom.pose.yaw)
            if abs(error) < 0.05:
                self._phase = _Phase.DRIVE
                self._last_xy = (x, y)
                self._progress_at = None
            else:
                turn = math.copysign(min(config.max_angular_rps, 2.5 * abs(error) + 0.2), error)
                return Action(Velocity(0.0, turn), decision)
        # DRIVE
        if self._last_xy is not None:
            self._drive_left_m -= math.hypot(x - self._last_xy[0], y - self._last_xy[1])
        self._last_xy = (x, y)
        blocked = observation.front_clearance_m < config.stop_distance_m + 0.1
        if self._drive_left_m <= 0 or blocked or self._stuck(observation):
            why = "obstacle ahead" if blocked else "move done"
            decision = self._new_move(observation, why)
            return Action(Velocity(0.0, 0.0), decision)
        return Action(Velocity(config.max_linear_mps, 0.0), decision)
