"""The local map's revisited keyframes, found through their camera centres, are the ones a test
of every keyframe finds."""

from __future__ import annotations

import math

import numpy as np

from objnav.slam import Keyframe, RgbdOdometry, SlamConfig
from objnav.slam.geometry import Matrix, invert, planar, rotation_angle


def _every_keyframe(odometry: RgbdOdometry, predicted: Matrix) -> list[int]:
    """The selection as it was made before the centres: every older keyframe tested."""
    config = odometry.config
    keyframes = list(odometry.keyframes)
    camera = predicted @ odometry._camera_in_base
    nearby = []
    for keyframe in keyframes[:-config.local_map_keyframes]:
        offset = invert(keyframe.camera_pose) @ camera
        distance = float(np.linalg.norm(offset[:3, 3]))
        angle = rotation_angle(offset)
        if distance < config.revisit_distance_m and angle < config.revisit_angle_rad:
            nearby.append((distance + angle, keyframe.index))
    nearby.sort()
    recent = [k.index for k in keyframes[-config.local_map_keyframes:]]
    return [index for _, index in nearby[:config.revisit_keyframes]] + recent


def test_revisited_keyframes_are_those_every_keyframe_tested_gives() -> None:
    rng = np.random.default_rng(4)
    odometry = RgbdOdometry(SlamConfig())
    # 300 keyframes over a 4 x 4 m room, at any heading.
    for index in range(300):
        base = planar(*rng.uniform(0, 4, 2), rng.uniform(-math.pi, math.pi))
        camera = np.asarray(base @ odometry._camera_in_base)
        keyframe = Keyframe(index, index, camera, np.zeros((0, 3)), np.zeros((0, 32), np.uint8))
        odometry._state.keyframes.append(keyframe)
        odometry._add_centre(index, camera[:3, 3])
    chosen_any = 0
    for _ in range(400):
        predicted = planar(*rng.uniform(0, 4, 2), rng.uniform(-math.pi, math.pi))
        found = [k.index for k in odometry._local_map(predicted)]
        assert found == _every_keyframe(odometry, predicted)
        chosen_any += len(found) > odometry.config.local_map_keyframes
    assert chosen_any > 100  # the test sees revisits, not only the latest keyframes
