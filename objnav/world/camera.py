"""The robot's RGB-D camera as an episode configures it: resolution, field of view, depth range,
mount and whether its depth is noisy (the simulator renders it, the brain reads its mount)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from objnav.messages.convert import Intrinsics

MIN_WIDTH, MIN_HEIGHT = 16, 12
MAX_WIDTH, MAX_HEIGHT = 640, 480


@dataclass(frozen=True)
class CameraConfig:
    width: int = 320
    height: int = 240
    hfov_rad: float = math.pi / 3
    near_m: float = 0.05
    far_m: float = 10.0
    # A Kinect on a mast, tilted down so that table tops and the floor ahead are both in view.
    height_m: float = 0.8
    pitch_rad: float = 0.26  # downward tilt (15 degrees)
    depth_noise: bool = False

    def __post_init__(self) -> None:
        if not (MIN_WIDTH <= self.width <= MAX_WIDTH and MIN_HEIGHT <= self.height <= MAX_HEIGHT):
            raise ValueError(f"camera resolution {self.width}x{self.height} is outside "
                             f"{MIN_WIDTH}x{MIN_HEIGHT} .. {MAX_WIDTH}x{MAX_HEIGHT}")
        if not 0 < self.hfov_rad < math.pi:
            raise ValueError(f"horizontal field of view {self.hfov_rad} rad is not in (0, pi)")

    @property
    def intrinsics(self) -> Intrinsics:
        # numpy and the message types only where a camera is used, not where one is described
        # (objnav --help lists the camera's limits).
        from objnav.messages.convert import Intrinsics

        return Intrinsics.from_horizontal_fov(self.width, self.height, self.hfov_rad)

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2 * math.atan(math.tan(self.hfov_rad / 2) * self.height / self.width))
