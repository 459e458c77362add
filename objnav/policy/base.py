"""What every search strategy sees and does at each control step."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from objnav.messages.convert import Decision, Detection, Intrinsics, Odometry, Velocity
from objnav.semantic.model import SemanticModel


@dataclass(frozen=True)
class PolicyConfig:
    target: str
    # The semantic association model (strategies that use a prior); None for the others.
    model: SemanticModel | None = None
    max_linear_mps: float = 0.26
    max_angular_rps: float = 1.82
    robot_radius_m: float = 0.18
    # Closer than this to what is ahead, the robot does not drive forward.
    stop_distance_m: float = 0.45
    # The target counts as reached when it is in view and this close (depth).
    arrive_distance_m: float = 0.8


@dataclass(frozen=True)
class Observation:
    stamp_ns: int
    odom: Odometry
    detections: tuple[Detection, ...]  # from the latest camera frame
    frame_stamp_ns: int | None
    front_clearance_m: float  # free depth straight ahead, inf when nothing is seen
    intrinsics: Intrinsics | None
    # Where each detection is on the floor plane, in the odometry frame (None without depth).
    positions: tuple[tuple[float, float] | None, ...] = ()


@dataclass(frozen=True)
class Action:
    velocity: Velocity
    decision: Decision | None = None


class Policy(Protocol):
    @property
    def name(self) -> str: ...

    def act(self, observation: Observation) -> Action: ...


def bearing_of(detection: Detection, intrinsics: Intrinsics) -> float:
    """Angle (rad, positive to the left) from the optical axis to the detection's centre."""
    u, _ = detection.centre
    return -math.atan2(u - intrinsics.cx, intrinsics.fx)


def best_of_class(detections: tuple[Detection, ...], name: str) -> Detection | None:
    matching = [d for d in detections if d.class_name == name]
    return max(matching, key=lambda d: (d.pixels, d.instance_id), default=None)


def approach(detection: Detection, observation: Observation, config: PolicyConfig) -> Velocity:
    """Steer toward a detection; drive while it is roughly ahead and there is room."""
    if observation.intrinsics is None:
        return Velocity()
    bearing = bearing_of(detection, observation.intrinsics)
    angular = max(-config.max_angular_rps, min(config.max_angular_rps, 2.0 * bearing))
    distance = detection.position[2] if detection.position else math.inf
    room = min(observation.front_clearance_m, distance)
    linear = config.max_linear_mps if abs(bearing) < 0.35 and room > config.stop_distance_m else 0.0
    return Velocity(linear, angular)
