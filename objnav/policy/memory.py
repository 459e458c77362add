"""Where objects were seen: detections on the floor plane, merged per instance (or, without
instance ids, per class within SAME_OBJECT_M), their positions refined by later views."""

from __future__ import annotations

import math
from dataclasses import dataclass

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


class ObjectMemory:
    def __init__(self) -> None:
        self.objects: list[Remembered] = []

    def remember(self, observation: Observation) -> None:
        for detection, where in zip(observation.detections, observation.positions, strict=False):
            if where is None:
                continue
            instance = int(detection.instance_id) if detection.instance_id.isdigit() else -1
            known = next((m for m in self.objects if m.class_name == detection.class_name and (
                (instance >= 0 and m.instance_id == instance)
                or math.hypot(m.x - where[0], m.y - where[1]) < SAME_OBJECT_M)), None)
            if known is None:
                self.objects.append(Remembered(detection.class_name, instance, *where))
            else:  # running average: estimates from nearer views refine it
                known.x, known.y = (known.x + where[0]) / 2, (known.y + where[1]) / 2

    def nearest(self, class_name: str, x: float, y: float) -> Remembered | None:
        """The remembered object of ``class_name`` nearest to (x, y)."""
        return min((m for m in self.objects if m.class_name == class_name),
                   key=lambda m: (math.hypot(m.x - x, m.y - y), m.instance_id), default=None)
