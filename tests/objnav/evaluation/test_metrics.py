"""ATE and RPE: the reference figures on TUM freiburg1_xyz, and hand-computed drifts."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from objnav.evaluation import (
    AlignmentMethod,
    AssociationMethod,
    EvaluationError,
    RpeDefinition,
    RpeUnit,
    Trajectory,
    evaluate_trajectories,
    read_tum,
    relative_pose_error_evo,
    relative_pose_error_tum,
)
from objnav.evaluation.metrics import tum_closest_index, tum_closest_indices
from objnav.paths import datasets_dir

TOL = 1e-9  # the task asks 1e-4 m; these agree far closer


@pytest.fixture(scope="module")
def fr1_xyz() -> tuple[Trajectory, Trajectory]:
    folder = datasets_dir() / "tum-fr1_xyz"
    return read_tum(folder / "groundtruth.txt"), read_tum(folder / "rgbdslam.txt")


def test_reference_figures_of_the_data_readme(fr1_xyz: tuple[Trajectory, Trajectory]) -> None:
    gt, est = fr1_xyz
    # evaluate_ate.py, max difference 0.02 s, SE(3): 0.013473 m over 786 pairs.
    result = evaluate_trajectories(gt, est)
    assert result.ate.translation_m.count == 786
    assert result.ate.translation_m.rmse == pytest.approx(0.013473, abs=5e-7)
    # Without alignment, pairs within 0.01 s: 0.020079 m over 785 pairs.
    unaligned = evaluate_trajectories(gt, est, max_diff_s=0.01, alignment=AlignmentMethod.NONE)
    assert unaligned.ate.translation_m.count == 785
    assert unaligned.ate.translation_m.rmse == pytest.approx(0.020079, abs=5e-7)


def test_evo_figures(fr1_xyz: tuple[Trajectory, Trajectory]) -> None:
    """evo 1.38.1 (associate_trajectories max_diff 0.02, align, APE / RPE delta 1 frame)."""
    gt, est = fr1_xyz
    se3 = evaluate_trajectories(gt, est, association=AssociationMethod.EVO)
    ate = se3.ate.translation_m
    assert (ate.count, ate.rmse, ate.mean, ate.median, ate.std, ate.min, ate.max) == pytest.approx(
        (786, 0.01347346776990678, 0.012029476392023605, 0.011175751133287705,
         0.0060684455571804845, 0.0009387027206617573, 0.03472720168113181), abs=TOL)
    assert se3.rpe_per_frame is not None and se3.rpe_per_frame.definition is RpeDefinition.EVO
    assert se3.rpe_per_frame.translation_m.count == 785
    assert se3.rpe_per_frame.translation_m.rmse == pytest.approx(0.005759246782235049, abs=TOL)
    assert se3.rpe_per_frame.rotation_deg.rmse == pytest.approx(0.35282746125711173, abs=TOL)
    sim3 = evaluate_trajectories(gt, est, association=AssociationMethod.EVO,
                                 alignment=AlignmentMethod.SIM3)
    assert sim3.ate.translation_m.rmse == pytest.approx(0.01339405487426924, abs=TOL)
    assert sim3.ate.alignment.scale == pytest.approx(1.0079236662, abs=1e-9)
    assert sim3.rpe_per_frame is not None
    assert sim3.rpe_per_frame.translation_m.rmse == pytest.approx(0.005800113068832015, abs=TOL)
    unaligned = evaluate_trajectories(gt, est, association=AssociationMethod.EVO, max_diff_s=0.01,
                                      alignment=AlignmentMethod.NONE)
    assert unaligned.ate.translation_m.count == 785
    assert unaligned.ate.translation_m.rmse == pytest.approx(0.020079418378506592, abs=TOL)


def test_evaluate_rpe_figures(fr1_xyz: tuple[Trajectory, Trajectory]) -> None:
    """evaluate_rpe.py --fixed_delta --delta 1 --delta_unit f / s (run under Python 3)."""
    gt, est = fr1_xyz
    frame = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.FRAMES)
    assert frame.translation_m.count == 783  # 788 poses, last pairs dropped, far from gt skipped
    assert frame.translation_m.rmse == pytest.approx(0.005763446309976636, abs=TOL)
    assert frame.translation_m.max == pytest.approx(0.021212294475447094, abs=TOL)
    assert frame.rotation_deg.rmse == pytest.approx(0.35296896096692754, abs=TOL)
    assert frame.rotation_deg.median == pytest.approx(0.2629549723956151, abs=TOL)
    second = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.SECONDS)
    assert second.translation_m.count == 753
    assert second.translation_m.rmse == pytest.approx(0.02121744407912671, abs=TOL)
    assert second.translation_m.mean == pytest.approx(0.019523663952437948, abs=TOL)
    assert second.rotation_deg.rmse == pytest.approx(0.9344804594167395, abs=TOL)


def test_the_reference_evaluation_is_fast(fr1_xyz: tuple[Trajectory, Trajectory]) -> None:
    gt, est = fr1_xyz
    start = time.perf_counter()
    evaluate_trajectories(gt, est)
    assert time.perf_counter() - start < 0.5


def drifting_pair(step_error: np.ndarray, n: int = 31, rate_hz: float = 10.0,
                  ) -> tuple[Trajectory, Trajectory]:
    """Ground truth straight along a 30-degree heading at 1 m/s; the estimate integrates each
    true step with a constant error transform D after it: est_i+1 = est_i (gt_i^-1 gt_i+1) D."""
    heading = Rotation.from_euler("z", 30, degrees=True)
    stamps = 100.0 + np.arange(n) / rate_hz
    gt_positions = heading.apply(np.column_stack([np.arange(n) / rate_hz, np.zeros(n), np.zeros(n)]))
    gt_quat = np.tile(heading.as_quat(), (n, 1))
    gt = Trajectory(stamps, gt_positions, gt_quat, "gt")
    true = gt.matrices()
    poses = [true[0]]
    for i in range(n - 1):
        poses.append(poses[-1] @ np.linalg.inv(true[i]) @ true[i + 1] @ step_error)
    est = np.array(poses)
    return gt, Trajectory(stamps.copy(), est[:, :3, 3], Rotation.from_matrix(est[:, :3, :3]).as_quat(),
                          "est")


def translation_step(dx: float) -> np.ndarray:
    d = np.eye(4)
    d[0, 3] = dx
    return d


def test_rpe_of_a_known_translational_drift() -> None:
    gt, est = drifting_pair(translation_step(0.01))  # 1 cm too far on every 10 cm step
    for definition in (RpeDefinition.TUM, RpeDefinition.EVO):
        result = evaluate_trajectories(gt, est, alignment=AlignmentMethod.NONE, rpe=definition)
        frame, second = result.rpe_per_frame, result.rpe_per_second
        assert frame is not None and second is not None
        np.testing.assert_allclose(frame.translation_errors_m, 0.01, atol=1e-12)
        np.testing.assert_allclose(frame.rotation_errors_rad, 0.0, atol=1e-7)
        np.testing.assert_allclose(second.translation_errors_m, 0.10, atol=1e-12)  # 10 steps
    tum_frame = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.FRAMES)
    assert tum_frame.translation_m.count == 29  # 31 poses: pairs (i, i+1), none ending last
    evo_frame = relative_pose_error_evo(gt.matrices(), est.matrices(), est.stamps)
    assert evo_frame.translation_m.count == 30  # consecutive pairs (0,1) .. (29,30)
    seconds = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.SECONDS)
    assert seconds.translation_m.count == 20  # i + 10 frames, j = 30 (the last) excluded


def test_rpe_of_a_known_rotational_drift_shows_where_the_definitions_differ() -> None:
    # One degree of yaw too much on every step: both see 1 degree per frame. evo's error
    # inv(Q_rel) P_rel is the step error itself, with no translation; evaluate_rpe.py's
    # P_rel inv(Q_rel) turns the 0.1 m step by 1 degree: 2 * 0.1 * sin(0.5 deg).
    step = np.eye(4)
    step[:3, :3] = Rotation.from_euler("z", 1, degrees=True).as_matrix()
    gt, est = drifting_pair(step)
    evo = relative_pose_error_evo(gt.matrices(), est.matrices(), est.stamps)
    np.testing.assert_allclose(evo.rotation_errors_rad, math.radians(1), atol=1e-12)
    np.testing.assert_allclose(evo.translation_errors_m, 0.0, atol=1e-12)
    assert evo.rotation_deg.rmse == pytest.approx(1.0, abs=1e-9)
    tum = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.FRAMES)
    np.testing.assert_allclose(tum.rotation_errors_rad, math.radians(1), atol=1e-7)
    np.testing.assert_allclose(tum.translation_errors_m, 0.2 * math.sin(math.radians(0.5)),
                               atol=1e-12)


def test_a_sim3_scale_enters_the_rpe() -> None:
    gt, est = drifting_pair(translation_step(0.0))
    half = Trajectory(est.stamps, est.positions * 0.5, est.quaternions, "half-size")
    result = evaluate_trajectories(gt, half, alignment=AlignmentMethod.SIM3)
    assert result.ate.alignment.scale == pytest.approx(2.0, abs=1e-12)
    assert result.ate.translation_m.rmse == pytest.approx(0.0, abs=1e-12)
    assert result.rpe_per_frame is not None
    assert result.rpe_per_frame.translation_m.max == pytest.approx(0.0, abs=1e-12)
    rigid = evaluate_trajectories(gt, half, alignment=AlignmentMethod.SE3)
    assert rigid.rpe_per_frame is not None
    assert rigid.rpe_per_frame.translation_m.rmse == pytest.approx(0.05, abs=1e-12)


def test_pairs_beyond_max_pairs_are_sampled_reproducibly() -> None:
    gt, est = drifting_pair(translation_step(0.01))
    a = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.FRAMES, max_pairs=7)
    b = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.FRAMES, max_pairs=7)
    assert a.translation_m.count == 7
    np.testing.assert_array_equal(a.stamps, b.stamps)
    assert len(set(a.stamps.tolist())) == 7 and set(a.stamps.tolist()) <= set(est.stamps.tolist())


def test_a_too_short_estimate_leaves_the_per_second_rpe_out_with_a_note() -> None:
    gt, est = drifting_pair(translation_step(0.01), n=8)  # 0.7 s
    result = evaluate_trajectories(gt, est)
    assert result.rpe_per_second is None
    assert result.rpe_per_frame is not None
    assert any("per 1 seconds" in note for note in result.notes)
    with pytest.raises(EvaluationError, match="est: relative pose error per 1 seconds"):
        relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.SECONDS)


def test_zero_quaternions_are_left_out_of_the_tum_rpe_only() -> None:
    gt, est = drifting_pair(translation_step(0.01))
    quats = est.quaternions.copy()
    quats[5] = 0.0  # lost tracking, as some estimators write it
    lost = Trajectory(est.stamps, est.positions, quats, "lost")
    result = evaluate_trajectories(gt, lost, alignment=AlignmentMethod.NONE)
    assert result.ate.translation_m.count == 31  # evaluate_ate.py uses positions only
    frame = relative_pose_error_tum(gt, lost, delta=1.0, unit=RpeUnit.FRAMES)
    assert frame.translation_m.count == 28 and est.stamps[5] not in frame.stamps


@pytest.mark.parametrize("seed", range(4))
def test_vectorised_closest_index_equals_the_scripts_binary_search(seed: int) -> None:
    rng = np.random.default_rng(seed)
    values = np.unique(np.round(rng.uniform(0, 100, 300), 1 + seed % 2))
    midpoints = (values[:-1] + values[1:]) / 2  # exact ties between neighbours
    targets = np.concatenate([rng.uniform(-10, 110, 500), midpoints, values, [values[0] + 0.0]])
    expected = [tum_closest_index(values, float(t)) for t in targets]
    assert tum_closest_indices(values, targets).tolist() == expected
    frames = np.arange(25, dtype=np.float64)
    assert tum_closest_indices(frames, frames + 1.0).tolist() == [
        tum_closest_index(frames, float(f) + 1.0) for f in frames]
