"""Where objects were seen: detections on the floor plane, merged per instance (or, without
instance ids, per class within SAME_OBJECT_M), their positions refined by later views; and where
goals were given up."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from objnav.policy.base import Observation

# An object seen again within this distance of a remembered one of its class is the same.
SAME_OBJECT_M = 0.6


@dataclass
class Remembered:
    class_name: str
    instance_id: int
    x: float
    y: float
    visited: bool = False
    # The robot's distance from it at its nearest detection so far (m).
    nearest_seen_m: float = math.inf
    # Where the robot stood at that detection: the object's line of sight runs to it.
    seen_from: tuple[float, float] | None = None


class ObjectMemory:
    def __init__(self) -> None:
        self.objects: list[Remembered] = []

    def remember(self, observation: Observation) -> None:
        rx, ry = observation.odom.pose.position[:2]
        for detection, where in zip(observation.detections, observation.positions, strict=False):
            if where is None:
                continue
            instance = int(detection.instance_id) if detection.instance_id.isdigit() else -1
            known = next((m for m in self.objects if m.class_name == detection.class_name and (
                (instance >= 0 and m.instance_id == instance)
                or math.hypot(m.x - where[0], m.y - where[1]) < SAME_OBJECT_M)), None)
            if known is None:
                known = Remembered(detection.class_name, instance, *where)
                self.objects.append(known)
            else:  # running average: estimates from nearer views refine it
                known.x, known.y = (known.x + where[0]) / 2, (known.y + where[1]) / 2
            seen_m = math.hypot(where[0] - rx, where[1] - ry)
            if seen_m < known.nearest_seen_m:
                known.nearest_seen_m, known.seen_from = seen_m, (float(rx), float(ry))

    def nearest(self, class_name: str, x: float, y: float) -> Remembered | None:
        """The remembered object of ``class_name`` nearest to (x, y)."""
        return min((m for m in self.objects if m.class_name == class_name),
                   key=lambda m: (math.hypot(m.x - x, m.y - y), m.instance_id), default=None)


@dataclass
class GivenUp:
    """Places where goals were given up (no progress, no path), with when: one rules out its
    neighbourhood for ``hold_ns`` (the map changes: a door may turn out open after all);
    ``for_good`` of them within ``radius_m`` of a place rule it out for the rest of the episode
    (0: never for good, as before SearchRevision.GIVEN_UP_KEPT)."""

    radius_m: float
    hold_ns: int
    for_good: int = 0
    places: list[tuple[int, float, float]] = field(default_factory=list)  # (when, x, y)

    def add(self, stamp_ns: int, x: float, y: float) -> None:
        self.places.append((stamp_ns, x, y))

    def times(self, x: float, y: float) -> int:
        """How many goals were given up within radius_m of (x, y)."""
        return sum(math.hypot(x - gx, y - gy) < self.radius_m for _, gx, gy in self.places)

    def ruled_out(self, stamp_ns: int, x: float, y: float) -> bool:
        if any(math.hypot(x - gx, y - gy) < self.radius_m
               for when, gx, gy in self.places if stamp_ns - when < self.hold_ns):
            return True
        return self.for_good > 0 and self.times(x, y) >= self.for_good
