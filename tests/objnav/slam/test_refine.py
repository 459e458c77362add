"""The Gauss-Newton refinement computes what its first, written-out version computed, to the
bit: its loop was rearranged for speed (invariants hoisted, shared products computed once), and
the poses a log records depend on every bit of it."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt
import pytest

import objnav.slam.odometry as O
from objnav.messages.convert import Intrinsics
from objnav.slam import SlamConfig
from objnav.slam.geometry import Matrix


def _reference_refine(camera_from_map: Matrix, object_points: npt.NDArray[np.float64],
                      image_points: npt.NDArray[np.float64], depth_m: npt.NDArray[np.float64],
                      sigma_px: npt.NDArray[np.float64], intrinsics: Intrinsics, error_px: float,
                      config: SlamConfig, position_prior: tuple[Matrix, float] | None = None
                      ) -> tuple[Matrix, npt.NDArray[np.intp]]:
    """objnav.slam.odometry._refine as first written (ff834d7), expression for expression."""
    pose = camera_from_map
    has_depth = np.isfinite(depth_m)
    depth_sigma = config.depth_noise_per_m2 * np.where(has_depth, depth_m, 1.0) ** 2
    depth_sigma = np.maximum(depth_sigma, 1e-3)
    fx, fy = intrinsics.fx, intrinsics.fy
    chosen = np.zeros(0, dtype=np.intp)
    for _ in range(2):
        error = O._reprojection_error(pose, object_points, image_points, intrinsics)
        chosen = np.flatnonzero(error < error_px)
        if len(chosen) < config.min_inliers:
            return pose, chosen
        points, pixels = object_points[chosen], image_points[chosen]
        sigma, measured, known = sigma_px[chosen], depth_m[chosen], has_depth[chosen]
        measured_sigma = depth_sigma[chosen]
        for _ in range(config.refine_iterations):
            optical = O.transform_points(pose, points)
            x, y, z = optical[:, 0], optical[:, 1], np.maximum(optical[:, 2], 1e-3)
            ru = (fx * x / z + intrinsics.cx - pixels[:, 0]) / sigma
            rv = (fy * y / z + intrinsics.cy - pixels[:, 1]) / sigma
            rz = np.where(known, (z - np.where(known, measured, 0.0)) / measured_sigma, 0.0)
            norm = np.sqrt(ru * ru + rv * rv + rz * rz)
            threshold = np.where(known, O._HUBER_PIXEL_DEPTH, O._HUBER_PIXEL)
            weight = np.where(norm <= threshold, 1.0, threshold / np.maximum(norm, 1e-12))
            n = len(points)
            # Jacobians of the residuals in a left perturbation (translation, rotation).
            ju = np.zeros((n, 6))
            jv = np.zeros((n, 6))
            jz = np.zeros((n, 6))
            ju[:, 0] = fx / z
            ju[:, 2] = -fx * x / (z * z)
            ju[:, 3] = -fx * x * y / (z * z)
            ju[:, 4] = fx * (1.0 + x * x / (z * z))
            ju[:, 5] = -fx * y / z
            jv[:, 1] = fy / z
            jv[:, 2] = -fy * y / (z * z)
            jv[:, 3] = -fy * (1.0 + y * y / (z * z))
            jv[:, 4] = fy * x * y / (z * z)
            jv[:, 5] = fy * x / z
            jz[:, 2] = 1.0
            jz[:, 3] = y
            jz[:, 4] = -x
            ju /= sigma[:, None]
            jv /= sigma[:, None]
            jz *= np.where(known, 1.0 / measured_sigma, 0.0)[:, None]
            w = weight[:, None]
            hessian = (ju * w).T @ ju + (jv * w).T @ jv + (jz * w).T @ jz
            gradient = (ju * w).T @ ru + (jv * w).T @ rv + (jz * w).T @ rz
            if position_prior is not None:
                # The predicted camera's centre in this camera's frame: zero where they agree,
                # whatever the two orientations.
                offset = np.asarray(pose @ position_prior[0])[:3, 3]
                jp = np.zeros((3, 6))
                jp[:, :3] = np.eye(3)
                jp[:, 3:] = -O._skew(offset)
                information = 1.0 / position_prior[1] ** 2
                hessian = hessian + information * (jp.T @ jp)
                gradient = gradient + information * (jp.T @ offset)
            try:
                delta = -np.linalg.solve(hessian, gradient)
            except np.linalg.LinAlgError:
                break
            update = np.eye(4)
            update[:3, :3] = cv2.Rodrigues(delta[3:].reshape(3, 1))[0]
            update[:3, 3] = delta[:3]
            pose = update @ pose
            if float(np.linalg.norm(delta)) < 1e-7:
                break
    error = O._reprojection_error(pose, object_points, image_points, intrinsics)
    return pose, np.flatnonzero(error < error_px)


@pytest.mark.parametrize("seed", range(24))
def test_the_refinement_gives_the_written_out_versions_pose_to_the_bit(seed: int) -> None:
    rng = np.random.default_rng(seed)
    intrinsics = Intrinsics(width=320, height=240, fx=277.0, fy=277.0, cx=160.0, cy=120.0)
    n = int(rng.integers(10, 400))
    pose = np.eye(4)
    pose[:3, :3] = cv2.Rodrigues(rng.normal(0.0, 0.05, 3))[0]
    pose[:3, 3] = rng.normal(0.0, 0.1, 3)
    optical = np.column_stack([rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n),
                               rng.uniform(0.5, 6.0, n)])
    points = (optical - pose[:3, 3]) @ pose[:3, :3]
    pixels = np.column_stack([
        intrinsics.fx * optical[:, 0] / optical[:, 2] + intrinsics.cx + rng.normal(0, 1.5, n),
        intrinsics.fy * optical[:, 1] / optical[:, 2] + intrinsics.cy + rng.normal(0, 1.5, n)])
    depth = np.where(rng.random(n) < 0.7, optical[:, 2] + rng.normal(0.0, 0.02, n), np.nan)
    sigma = O._OCTAVE_SCALE ** rng.integers(0, 4, n).astype(np.float64)
    config = SlamConfig.real_sensor() if seed % 2 else SlamConfig.simulated()
    prior = None
    if seed % 3 == 0:
        centre = np.eye(4)
        centre[:3, 3] = rng.normal(0.0, 0.2, 3)
        prior = (centre, 0.01)
    start = pose.copy()
    start[:3, 3] += rng.normal(0.0, 0.02, 3)
    found, chosen = O._refine(start, points, pixels, depth, sigma, intrinsics, 2.5, config, prior)
    expected, inliers = _reference_refine(start, points, pixels, depth, sigma, intrinsics, 2.5,
                                          config, prior)
    assert found.tobytes() == expected.tobytes()
    np.testing.assert_array_equal(chosen, inliers)
    assert seed % 4 or len(chosen) >= config.min_inliers  # most draws are refined, not refused
