"""The robot's body as an episode configures it (limits, footprint, odometry error) and its pose
on the floor plan."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RobotConfig:
    """Turtlebot3 Waffle-like limits and footprint."""

    radius_m: float = 0.18
    max_linear_mps: float = 0.26
    max_angular_rps: float = 1.82
    # Odometry error: scale errors and a noise per metre / radian travelled (seeded).
    odom_linear_scale_error: float = 0.01
    odom_angular_scale_error: float = 0.02
    odom_noise_per_m: float = 0.005
    odom_noise_per_rad: float = 0.005
    # Multiplies all four (record sim and bench nav --odometry-noise): 3 is three times the
    # drift; logs from before it ran at 1.
    odom_error_scale: float = 1.0

    def __post_init__(self) -> None:
        errors = (self.odom_linear_scale_error, self.odom_angular_scale_error,
                  self.odom_noise_per_m, self.odom_noise_per_rad, self.odom_error_scale)
        if not all(math.isfinite(e) and e >= 0 for e in errors):
            raise ValueError("odometry errors and their scale must be finite and not negative")


@dataclass
class PlanarPose:
    x: float
    y: float
    yaw: float
