"""Umeyama alignment: known transforms and scales recovered, reflections refused, and the same
rotation as evaluate_ate.py's align() on the real TUM trajectories."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from objnav.evaluation import AlignmentMethod, EvaluationError, align, associate, read_tum
from objnav.paths import datasets_dir


def known_motion(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(60, 3)) * [2.0, 1.0, 0.3]
    rotation = Rotation.from_euler("zyx", [40, -15, 7], degrees=True).as_matrix()
    translation = np.array([1.5, -0.25, 3.0])
    return points, rotation, translation


def test_se3_recovers_a_known_rigid_motion() -> None:
    est, rotation, translation = known_motion()
    gt = est @ rotation.T + translation
    alignment = align(est, gt, AlignmentMethod.SE3)
    np.testing.assert_allclose(alignment.rotation, rotation, atol=1e-12)
    np.testing.assert_allclose(alignment.translation, translation, atol=1e-12)
    assert alignment.scale == 1.0
    np.testing.assert_allclose(alignment.apply(est), gt, atol=1e-12)


def test_sim3_recovers_a_known_scale() -> None:
    est, rotation, translation = known_motion(1)
    gt = 2.5 * est @ rotation.T + translation
    alignment = align(est, gt, AlignmentMethod.SIM3)
    assert alignment.scale == pytest.approx(2.5, abs=1e-12)
    np.testing.assert_allclose(alignment.rotation, rotation, atol=1e-12)
    np.testing.assert_allclose(alignment.translation, translation, atol=1e-12)
    np.testing.assert_allclose(alignment.apply(est), gt, atol=1e-11)
    # SE(3) on the same points cannot absorb the scale.
    rigid = align(est, gt, AlignmentMethod.SE3)
    assert np.max(np.linalg.norm(rigid.apply(est) - gt, axis=1)) > 0.5


def test_none_is_the_identity() -> None:
    est, _, _ = known_motion(2)
    alignment = align(est, est + 1.0, AlignmentMethod.NONE)
    np.testing.assert_array_equal(alignment.apply(est), est)
    assert alignment.method is AlignmentMethod.NONE


def test_a_mirror_image_is_fitted_by_a_rotation_not_a_reflection() -> None:
    est, _, _ = known_motion(3)
    mirrored = est * [1.0, 1.0, -1.0]
    alignment = align(est, mirrored, AlignmentMethod.SE3)
    assert np.linalg.det(alignment.rotation) == pytest.approx(1.0, abs=1e-12)


def test_points_on_a_line_align_and_one_point_has_no_scale() -> None:
    # A robot driving straight: evo refuses (rank 1), evaluate_ate.py aligns, and so does objnav.
    t = np.linspace(0.0, 5.0, 20)[:, None]
    est = t * [1.0, 0.0, 0.0]
    gt = t * [0.0, 1.0, 0.0] + [2.0, 0.0, 0.0]
    alignment = align(est, gt, AlignmentMethod.SE3)
    np.testing.assert_allclose(alignment.apply(est), gt, atol=1e-12)
    with pytest.raises(EvaluationError, match="one point; no Sim"):
        align(np.ones((5, 3)), gt[:5], AlignmentMethod.SIM3)


def test_same_rotation_as_evaluate_ate_align_on_the_tum_trajectories() -> None:
    gt = read_tum(datasets_dir() / "tum-fr1_xyz" / "groundtruth.txt")
    est = read_tum(datasets_dir() / "tum-fr1_xyz" / "rgbdslam.txt")
    matches = associate(gt, est)
    model = est.positions[matches.est_index].T  # evaluate_ate.py: align(second_xyz, first_xyz)
    data = gt.positions[matches.gt_index].T
    # evaluate_ate.py's align(): W = sum of outer(model_zc, data_zc), SVD of W^T, rot = U S Vh.
    model_zc = model - model.mean(axis=1, keepdims=True)
    data_zc = data - data.mean(axis=1, keepdims=True)
    w = np.zeros((3, 3))
    for k in range(model.shape[1]):
        w += np.outer(model_zc[:, k], data_zc[:, k])
    u, _, vh = np.linalg.svd(w.T)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vh) < 0:
        s[2, 2] = -1
    rot = u @ s @ vh
    trans = data.mean(axis=1) - rot @ model.mean(axis=1)
    alignment = align(model.T, data.T, AlignmentMethod.SE3)
    np.testing.assert_allclose(alignment.rotation, rot, atol=1e-12)
    np.testing.assert_allclose(alignment.translation, trans, atol=1e-12)
