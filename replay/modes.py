"""The choices replay commands offer (engines, detection sources), in a module of their own so
that the command line can list them without importing what runs them."""

from __future__ import annotations

from enum import Enum, StrEnum

# The optional extra that brings Ray (``--engine ray``).
RAY_EXTRA = "objnav[ray]"


class BatchEngine(StrEnum):
    PROCESS = "process"  # concurrent.futures on this machine
    RAY = "ray"  # a Ray cluster: the one ray.init() finds, else a local one


class DetectionSource(StrEnum):
    """Where a real run's detections come from."""

    LOGGED = "logged"  # the log's /detections, made on the robot
    NONE = "none"
    TORCHSCRIPT = "torchscript"
    MASKRCNN = "maskrcnn"


class Nodes(Enum):
    """Which nodes a replay re-runs: all of them on the logged sensors, or only the policy on
    the logged perception (detections)."""

    ALL = "all"
    POLICY = "policy"
