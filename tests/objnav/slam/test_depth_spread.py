"""The refinement's depth residual weighed by the depth's spread round the keypoint
(SlamConfig.depth_spread_share, SLAM revision 2 on): a wall seen at a grazing angle, whose depth
readings are centimetres off, no longer pulls the fix away from what the pixels say."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objnav.messages.convert import Intrinsics
from objnav.slam import SlamConfig, SlamError, SlamRevision
from objnav.slam.geometry import invert, rotation_angle
from objnav.slam.odometry import _refine

INTRINSICS = Intrinsics(320, 240, 277.0, 277.0, 159.5, 119.5)


def wall_and_room() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A camera at the origin (map = its optical frame): a wall 0.4 m to its right running
    along the view (points 0.5-2.5 m ahead), and the room 3-5 m ahead. Returns the points, their
    exact pixels, the depth each reads (the wall's 2 cm too far: the pixel beside the keypoint
    on a grazing surface) and the spread of its 3x3 neighbourhood (the wall's 3 cm)."""
    rng = np.random.default_rng(8)
    wall = np.column_stack([np.full(60, 0.4), rng.uniform(-0.3, 0.3, 60), rng.uniform(0.5, 2.5, 60)])
    room = np.column_stack([rng.uniform(-2.0, 0.3, 60), rng.uniform(-1.0, 1.0, 60),
                            rng.uniform(3.0, 5.0, 60)])
    points = np.vstack([wall, room])
    pixels = np.column_stack([INTRINSICS.fx * points[:, 0] / points[:, 2] + INTRINSICS.cx,
                              INTRINSICS.fy * points[:, 1] / points[:, 2] + INTRINSICS.cy])
    on_wall = np.arange(len(points)) < len(wall)
    depth = points[:, 2] + np.where(on_wall, 0.02, 0.0)
    spread = np.where(on_wall, 0.03, 0.001)
    return points, pixels, depth, spread


def refined(share: float) -> np.ndarray:
    points, pixels, depth, spread = wall_and_room()
    config = SlamConfig(refine_iterations=10, depth_spread_share=share)
    pose, chosen = _refine(np.eye(4), points, pixels, depth, np.ones(len(points)), INTRINSICS,
                           3.0, config, None, spread)
    assert len(chosen) > 100
    return invert(pose)  # map_T_camera: the identity is the truth


def test_the_spread_keeps_a_grazing_walls_depth_from_pulling_the_fix() -> None:
    alone, weighed = refined(0.0), refined(1.0)
    # At the sensor's noise alone (1 mm at 0.5-2.5 m) the wall's 2 cm pull the camera toward it
    # and turn it; weighed by the spread, the pixels hold it.
    assert np.linalg.norm(alone[:3, 3]) > 0.005
    assert np.linalg.norm(weighed[:3, 3]) < 0.5 * np.linalg.norm(alone[:3, 3])
    assert rotation_angle(weighed) < 0.5 * rotation_angle(alone)


def test_the_simulated_robot_weighs_the_spread_from_revision_2_and_real_sensors_do_not() -> None:
    assert SlamConfig.simulated(SlamRevision.DEPTH_REFINED).depth_spread_share == 0.0
    assert SlamConfig.simulated(SlamRevision.DEPTH_SPREAD).depth_spread_share == 1.0
    assert SlamConfig.real_sensor().depth_spread_share == 0.0


@pytest.mark.parametrize("share", [-0.5, math.nan, math.inf])
def test_a_bad_share_is_a_slam_error(share: float) -> None:
    with pytest.raises(SlamError, match="depth_spread_share"):
        SlamConfig(depth_spread_share=share)
