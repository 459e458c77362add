"""Rigid transforms as 4x4 matrices, the camera mount, and depth back-projection.

Frames: the base (x forward, y left, z up, on the floor under the robot's centre), the camera's
optical frame (x right, y down, z forward), and the map frame (the base frame at the first pose).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from objnav.messages.convert import Intrinsics, Pose

Matrix = npt.NDArray[np.float64]
Points = npt.NDArray[np.float64]

# Optical axes in the base frame of a level camera: z_opt = x_base, x_opt = -y_base, y_opt = -z_base.
_LEVEL_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def camera_in_base(height_m: float, pitch_rad: float) -> Matrix:
    """base_T_camera for a camera at ``height_m`` over the base, tilted down by ``pitch_rad``."""
    c, s = math.cos(pitch_rad), math.sin(pitch_rad)
    tilt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    transform = np.eye(4)
    transform[:3, :3] = tilt @ _LEVEL_OPTICAL
    transform[2, 3] = height_m
    return transform


def planar(x: float, y: float, yaw: float) -> Matrix:
    transform = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    transform[:2, :2] = [[c, -s], [s, c]]
    transform[0, 3], transform[1, 3] = x, y
    return transform


def yaw_of(transform: Matrix) -> float:
    return math.atan2(float(transform[1, 0]), float(transform[0, 0]))


def onto_ground_plane(base_pose: Matrix) -> Matrix:
    """The nearest pose of a robot that drives on the floor: z, roll and pitch dropped."""
    return planar(float(base_pose[0, 3]), float(base_pose[1, 3]), yaw_of(base_pose))


def invert(transform: Matrix) -> Matrix:
    inverse = np.eye(4)
    rotation = transform[:3, :3]
    inverse[:3, :3] = rotation.T
    inverse[:3, 3] = -rotation.T @ transform[:3, 3]
    return inverse


def transform_points(transform: Matrix, points: Points) -> Points:
    return np.asarray(points @ transform[:3, :3].T + transform[:3, 3])


def rotation_angle(transform: Matrix) -> float:
    cos = (float(np.trace(transform[:3, :3])) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, cos)))


def matrix_from_pose(pose: Pose) -> Matrix:
    x, y, z, w = pose.orientation
    transform = np.eye(4)
    transform[:3, :3] = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    transform[:3, 3] = pose.position
    return transform


def pose_from_matrix(transform: Matrix) -> Pose:
    r = transform[:3, :3]
    trace = float(np.trace(r))
    # Shepperd's method: divide by the largest of the four candidates for stability.
    if trace > 0:
        s = math.sqrt(trace + 1.0) * 2
        q = ((r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4)
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        q = (s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s)
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        q = ((r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s)
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        q = ((r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4, (r[1, 0] - r[0, 1]) / s)
    if q[3] < 0:  # one sign for one rotation, so that equal poses write equal bytes
        q = (-q[0], -q[1], -q[2], -q[3])
    position = (float(transform[0, 3]), float(transform[1, 3]), float(transform[2, 3]))
    return Pose(position, (float(q[0]), float(q[1]), float(q[2]), float(q[3])))


def backproject(u: npt.NDArray[np.float64], v: npt.NDArray[np.float64],
                depth_m: npt.NDArray[np.float64], intrinsics: Intrinsics) -> Points:
    """Pixels (u, v) at depth (m) as (N, 3) points in the optical frame."""
    x = (u - intrinsics.cx) * depth_m / intrinsics.fx
    y = (v - intrinsics.cy) * depth_m / intrinsics.fy
    return np.column_stack([x, y, depth_m])


def depth_cloud(depth_mm: npt.NDArray[np.uint16], intrinsics: Intrinsics, stride: int,
                min_m: float, max_m: float) -> Points:
    """Every ``stride``-th pixel with a reading in [min_m, max_m], in the optical frame."""
    depth = depth_mm[::stride, ::stride].astype(np.float64) / 1000.0
    rows, cols = np.nonzero((depth >= min_m) & (depth <= max_m))
    u = cols.astype(np.float64) * stride
    v = rows.astype(np.float64) * stride
    return backproject(u, v, depth[rows, cols], intrinsics)
