from __future__ import annotations

import math

import numpy as np

from objnav.messages.convert import Pose
from objnav.slam.geometry import (
    camera_in_base,
    invert,
    matrix_from_pose,
    onto_ground_plane,
    planar,
    pose_from_matrix,
    transform_points,
    yaw_of,
)


def test_pose_and_matrix_round_trip() -> None:
    rng = np.random.default_rng(4)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q *= np.sign(q[3])
        pose = Pose(tuple(rng.normal(size=3)), tuple(q))
        back = pose_from_matrix(matrix_from_pose(pose))
        assert np.allclose(back.position, pose.position) and np.allclose(back.orientation, q)
        assert np.allclose(invert(matrix_from_pose(pose)) @ matrix_from_pose(pose), np.eye(4))


def test_the_camera_looks_forward_and_down_from_its_mast() -> None:
    mount = camera_in_base(0.8, math.radians(15))
    ahead = transform_points(mount, np.array([[0.0, 0.0, 1.0]]))[0]  # 1 m along the optical axis
    assert np.allclose(ahead, [math.cos(math.radians(15)), 0.0, 0.8 - math.sin(math.radians(15))])
    right = transform_points(mount, np.array([[1.0, 0.0, 0.0]]))[0] - mount[:3, 3]
    assert np.allclose(right, [0.0, -1.0, 0.0])  # optical x is the robot's right


def test_the_ground_plane_keeps_x_y_and_yaw() -> None:
    tilted = planar(1.0, 2.0, 0.5) @ matrix_from_pose(Pose((0, 0, 0.03), (0.02, -0.01, 0.0, 1.0)))
    flat = onto_ground_plane(tilted)
    assert flat[2, 3] == 0.0 and np.allclose(flat[:2, 3], [1.0, 2.0])
    assert abs(yaw_of(flat) - yaw_of(tilted)) < 1e-12 and np.allclose(flat[2, :3], [0, 0, 1])
