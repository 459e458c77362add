"""A differential-drive robot that cannot pass through what it meets, with drifting odometry."""

from __future__ import annotations

import math

import numpy as np

from objnav.messages.convert import Velocity
from objnav.world.geometry import Rect, clearance
from objnav.world.robot import PlanarPose, RobotConfig

# Motion is integrated in steps no longer than this, far below the robot's radius, so that no
# speed can carry the footprint across a wall between two checks.
MAX_STEP_M = 0.01
MAX_TURN_STEP_RAD = 0.05


def wrap_angle(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class Robot:
    """True pose and odometry pose; ``step`` applies a velocity command for ``dt`` seconds."""

    def __init__(self, config: RobotConfig, start: PlanarPose, obstacles: list[Rect],
                 rng: np.random.Generator) -> None:
        self.config = config
        self.pose = PlanarPose(start.x, start.y, start.yaw)
        self.odom = PlanarPose(0.0, 0.0, 0.0)
        self.obstacles = obstacles
        self._rng = rng
        k = config.odom_error_scale
        self._linear_scale = 1.0 + rng.normal(0.0, config.odom_linear_scale_error * k)
        self._angular_scale = 1.0 + rng.normal(0.0, config.odom_angular_scale_error * k)
        self.velocity = Velocity(0.0, 0.0)
        self.distance_travelled = 0.0
        self.bumped = False

    def free(self, x: float, y: float, obstacles: list[Rect] | None = None) -> bool:
        return clearance(self.obstacles if obstacles is None else obstacles, x, y) >= self.config.radius_m

    def clamp(self, command: Velocity) -> Velocity:
        c = self.config
        return Velocity(float(np.clip(command.linear, -c.max_linear_mps, c.max_linear_mps)),
                        float(np.clip(command.angular, -c.max_angular_rps, c.max_angular_rps)))

    def step(self, command: Velocity, dt: float) -> None:
        """Move for ``dt`` under ``command`` (clamped to the limits); stop at contact."""
        wanted = self.clamp(command)
        distance = wanted.linear * dt
        rotation = wanted.angular * dt
        steps = max(1, math.ceil(abs(distance) / MAX_STEP_M), math.ceil(abs(rotation) / MAX_TURN_STEP_RAD))
        ds, dtheta = distance / steps, rotation / steps
        # Only obstacles within reach of this step can be touched during it.
        reach = self.config.radius_m + abs(distance) + MAX_STEP_M
        nearby = [r for r in self.obstacles
                  if r.distance_to_point(self.pose.x, self.pose.y) <= reach]
        moved = 0.0
        turned = 0.0
        self.bumped = False
        for _ in range(steps):
            heading = self.pose.yaw + dtheta / 2
            nx = self.pose.x + ds * math.cos(heading)
            ny = self.pose.y + ds * math.sin(heading)
            if ds != 0.0 and not self.free(nx, ny, nearby):
                self.bumped = True
                ds = 0.0  # blocked: keep turning in place, do not advance
                nx, ny = self.pose.x, self.pose.y
            self.pose = PlanarPose(nx, ny, wrap_angle(self.pose.yaw + dtheta))
            moved += ds
            turned += dtheta
        self.distance_travelled += abs(moved)
        self.velocity = Velocity(moved / dt, turned / dt)
        self._integrate_odometry(moved, turned)

    def _integrate_odometry(self, moved: float, turned: float) -> None:
        c = self.config
        k = c.odom_error_scale
        measured_move = moved * self._linear_scale + self._rng.normal(
            0.0, c.odom_noise_per_m * k * math.sqrt(abs(moved)))
        measured_turn = turned * self._angular_scale + self._rng.normal(
            0.0, c.odom_noise_per_rad * k * math.sqrt(abs(turned)))
        heading = self.odom.yaw + measured_turn / 2
        self.odom = PlanarPose(self.odom.x + measured_move * math.cos(heading),
                               self.odom.y + measured_move * math.sin(heading),
                               wrap_angle(self.odom.yaw + measured_turn))
