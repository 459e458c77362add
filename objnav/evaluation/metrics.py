"""Absolute trajectory error and relative pose errors, as evaluate_ate.py / evaluate_rpe.py and
evo_ape / evo_rpe define them.

ATE: the translational distances between matched ground-truth positions and aligned estimate
positions (both tools agree). Statistics are numpy's: RMSE, mean, median, population std, min,
max, and the number of pairs.

RPE, two definitions (``RpeDefinition``):

- ``tum``, ``evaluate_rpe.py --fixed_delta --delta D --delta_unit f|s``: over the whole
  estimate (not the association), pose i is paired with the pose whose index (frames) or
  stamp (seconds) is closest to its own plus D, dropped when that is the last pose; each
  estimate pose is matched with the nearest ground-truth stamp, and a pair is skipped when
  either is further than twice the median ground-truth interval (``--max-diff`` plays no
  part). The error is ``inv(scale(inv(E_j) E_i)) inv(G_j) G_i``; translational error the norm
  of its translation, rotational error ``arccos((trace R - 1) / 2)``. More than
  ``max_pairs`` pairs are sampled with Python's ``random`` seeded 0, as the script does.
- ``evo``, ``evo_rpe --delta D --delta_unit f`` (consecutive pairs): on the associated and
  aligned trajectories, pairs (0, D), (D, 2D), ...; error ``inv(inv(Q_i) Q_j) inv(P_i) P_j``,
  rotational error the angle of its rotation vector. evo has no time delta, so the
  per-second RPE is always the ``tum`` one.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from objnav.evaluation.align import Alignment, AlignmentMethod, align
from objnav.evaluation.associate import (
    DEFAULT_MAX_DIFF_S,
    AssociationMethod,
    IndexArray,
    Matches,
    associate,
)
from objnav.evaluation.errors import EvaluationError
from objnav.evaluation.trajectory import FloatArray, Trajectory, pose_matrices

DEFAULT_RPE_MAX_PAIRS = 10_000  # evaluate_rpe.py's --max_pairs

Poses = npt.NDArray[np.float64]  # (N, 4, 4)


class RpeDefinition(StrEnum):
    TUM = "tum"
    EVO = "evo"


class RpeUnit(StrEnum):
    FRAMES = "frames"
    SECONDS = "seconds"


@dataclass(frozen=True)
class Statistics:
    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    count: int

    @classmethod
    def of(cls, errors: FloatArray) -> Statistics:
        if errors.size == 0:
            raise EvaluationError("no errors to summarise")
        return cls(rmse=float(np.sqrt(np.dot(errors, errors) / len(errors))),
                   mean=float(np.mean(errors)), median=float(np.median(errors)),
                   std=float(np.std(errors)), min=float(np.min(errors)), max=float(np.max(errors)),
                   count=int(errors.size))

    def scaled(self, factor: float) -> Statistics:
        return Statistics(self.rmse * factor, self.mean * factor, self.median * factor,
                          self.std * factor, self.min * factor, self.max * factor, self.count)

    def to_json(self) -> dict[str, float | int]:
        return {"rmse": self.rmse, "mean": self.mean, "median": self.median, "std": self.std,
                "min": self.min, "max": self.max, "pairs": self.count}


@dataclass(frozen=True, eq=False)
class AteResult:
    matches: Matches
    alignment: Alignment
    translation_m: Statistics
    stamps: FloatArray  # ground-truth stamp of each pair
    errors_m: FloatArray

    def to_json(self) -> dict[str, Any]:
        return {"association": self.matches.to_json(), "alignment": self.alignment.to_json(),
                "translation_m": self.translation_m.to_json()}


@dataclass(frozen=True, eq=False)
class RpeResult:
    definition: RpeDefinition
    delta: float
    unit: RpeUnit
    translation_m: Statistics
    rotation_deg: Statistics
    stamps: FloatArray  # the estimate's stamp at the start of each pair
    translation_errors_m: FloatArray
    rotation_errors_rad: FloatArray

    def to_json(self) -> dict[str, Any]:
        return {"definition": self.definition.value, "delta": self.delta, "unit": self.unit.value,
                "pairs": self.translation_m.count, "translation_m": self.translation_m.to_json(),
                "rotation_deg": self.rotation_deg.to_json()}


# --- ATE --------------------------------------------------------------------------------------

def absolute_trajectory_error(gt: Trajectory, est: Trajectory, matches: Matches,
                              method: AlignmentMethod) -> AteResult:
    gt_xyz = gt.positions[matches.gt_index]
    est_xyz = est.positions[matches.est_index]
    alignment = align(est_xyz, gt_xyz, method, source=f"{gt.source} and {est.source}")
    errors = np.linalg.norm(alignment.apply(est_xyz) - gt_xyz, axis=1)
    return AteResult(matches, alignment, Statistics.of(errors), gt.stamps[matches.gt_index], errors)


# --- RPE as evaluate_rpe.py -------------------------------------------------------------------

def tum_closest_index(values: FloatArray, target: float) -> int:
    """evaluate_rpe.py's ``find_closest_index``: a binary search keeping the best it visits."""
    beginning, end = 0, len(values)
    difference = abs(values[0] - target)
    best = 0
    while beginning < end:
        middle = (end + beginning) // 2
        if abs(values[middle] - target) < difference:
            difference = abs(values[middle] - target)
            best = middle
        if target == values[middle]:
            return middle
        if values[middle] > target:
            end = middle
        else:
            beginning = middle + 1
    return best


def tum_closest_indices(values: FloatArray, targets: FloatArray) -> IndexArray:
    """``tum_closest_index`` for many targets in sorted, unique ``values``.

    The search always visits both neighbours of a target's insertion point, and starts from
    index 0; its answer is the one of those closest to the target, the earliest visited on a
    tie. Where a tie leaves the visiting order to decide, the search itself is run.
    """
    n = len(values)
    p = np.searchsorted(values, targets, side="right")
    lo = np.clip(p - 1, 0, n - 1)
    hi = np.clip(p, 0, n - 1)
    d0 = np.abs(values[0] - targets)
    d_lo = np.abs(values[lo] - targets)
    d_hi = np.abs(values[hi] - targets)
    best_d = np.minimum(d0, np.minimum(d_lo, d_hi))
    result = np.where(d0 == best_d, 0, np.where(d_lo == best_d, lo, hi))
    ties = (((d_lo == best_d) & (d_hi == best_d) & (lo != hi) & (d0 != best_d))
            | ((d0 == best_d) & (((d_lo == best_d) & (lo != 0)) | ((d_hi == best_d) & (hi != 0)))))
    exact = (p > 0) & (values[lo] == targets)
    result = np.where(exact, lo, result)
    for k in np.flatnonzero(ties & ~exact):
        result[k] = tum_closest_index(values, float(targets[k]))
    return result.astype(np.intp)


def _scale_translation(poses: Poses, factor: float) -> Poses:
    if factor == 1.0:
        return poses
    out = np.array(poses, copy=True)
    out[:, :3, 3] *= factor
    return out


def relative_pose_error_tum(gt: Trajectory, est: Trajectory, *, delta: float, unit: RpeUnit,
                            offset_s: float = 0.0, scale: float = 1.0,
                            max_pairs: int = DEFAULT_RPE_MAX_PAIRS) -> RpeResult:
    """``evaluate_rpe.py --fixed_delta --delta DELTA --delta_unit f|s --offset --scale``."""
    # The script's reader drops lines whose quaternion is all zeros (lost tracking).
    gt_ok = ~np.all(gt.quaternions == 0.0, axis=1)
    est_ok = ~np.all(est.quaternions == 0.0, axis=1)
    stamps_gt, stamps_est = gt.stamps[gt_ok], est.stamps[est_ok]
    what = f"{gt.source} and {est.source}: relative pose error per {delta:g} {unit.value}"
    if len(stamps_gt) < 2 or len(stamps_est) < 2:
        raise EvaluationError(f"{what}: needs at least 2 poses in each")
    gt_poses = pose_matrices(gt.positions[gt_ok], gt.quaternions[gt_ok])
    est_poses = pose_matrices(est.positions[est_ok], est.quaternions[est_ok])

    # The script's overlap test: estimate stamps that are the nearest to their nearest
    # ground-truth stamp; fewer than two distinct ones means the files do not overlap.
    t_gt = stamps_gt[tum_closest_indices(stamps_gt, stamps_est + offset_s)]
    returned = np.unique(stamps_est[tum_closest_indices(stamps_est, t_gt - offset_s)])
    if len(returned) < 2:
        raise EvaluationError(f"{what}: the stamps hardly overlap ({len(returned)} estimate "
                              "pose is nearest to the ground truth)")

    n = len(stamps_est)
    index_est = stamps_est if unit is RpeUnit.SECONDS else np.arange(n, dtype=np.float64)
    j_all = tum_closest_indices(index_est, index_est + delta)
    pairs = [(i, int(j)) for i, j in enumerate(j_all.tolist()) if j != n - 1]
    if max_pairs != 0 and len(pairs) > max_pairs:
        pairs = random.Random(0).sample(pairs, max_pairs)
    if not pairs:
        raise EvaluationError(f"{what}: no pose pairs (the estimate spans "
                              f"{stamps_est[-1] - stamps_est[0]:.3f} s, {n} poses)")
    i_idx = np.array([i for i, _ in pairs], dtype=np.intp)
    j_idx = np.array([j for _, j in pairs], dtype=np.intp)

    gt_max_time_difference = 2 * float(np.median(np.diff(stamps_gt)))
    query_0 = stamps_est[i_idx] + offset_s
    query_1 = stamps_est[j_idx] + offset_s
    g0 = tum_closest_indices(stamps_gt, query_0)
    g1 = tum_closest_indices(stamps_gt, query_1)
    near = ((np.abs(stamps_gt[g0] - query_0) <= gt_max_time_difference)
            & (np.abs(stamps_gt[g1] - query_1) <= gt_max_time_difference))
    i_idx, j_idx, g0, g1 = i_idx[near], j_idx[near], g0[near], g1[near]
    if len(i_idx) < 2:
        raise EvaluationError(f"{what}: {len(i_idx)} pose pairs with ground truth within "
                              f"{gt_max_time_difference:.4f} s; at least 2 are needed")

    inv = np.linalg.inv
    est_motion = _scale_translation(inv(est_poses[j_idx]) @ est_poses[i_idx], scale)
    gt_motion = inv(gt_poses[g1]) @ gt_poses[g0]
    error = inv(est_motion) @ gt_motion
    trans = np.linalg.norm(error[:, :3, 3], axis=1)
    cos = (np.trace(error[:, :3, :3], axis1=1, axis2=2) - 1) / 2
    rot = np.arccos(np.minimum(1.0, np.maximum(-1.0, cos)))
    return RpeResult(RpeDefinition.TUM, delta, unit, Statistics.of(trans),
                     Statistics.of(rot).scaled(180.0 / np.pi), stamps_est[i_idx], trans, rot)


# --- RPE as evo_rpe ---------------------------------------------------------------------------

def _se3_inverse(poses: Poses) -> Poses:
    out = np.zeros_like(poses)
    r_t = np.transpose(poses[:, :3, :3], (0, 2, 1))
    out[:, :3, :3] = r_t
    out[:, :3, 3] = -np.einsum("nij,nj->ni", r_t, poses[:, :3, 3])
    out[:, 3, 3] = 1.0
    return out


def relative_pose_error_evo(gt_poses: Poses, est_poses: Poses, stamps: FloatArray, *,
                            delta: int = 1, source: str = "") -> RpeResult:
    """evo_rpe over associated (and aligned) poses, consecutive pairs ``delta`` frames apart."""
    if delta < 1:
        raise EvaluationError(f"{source}: RPE delta must be a positive number of frames")
    ids = np.arange(0, len(est_poses), delta)
    i_idx, j_idx = ids[:-1], ids[1:]
    if len(i_idx) == 0:
        raise EvaluationError(f"{source}: relative pose error per {delta} frames: no pose pairs "
                              f"among {len(est_poses)} matched poses")
    q_rel = _se3_inverse(gt_poses[i_idx]) @ gt_poses[j_idx]
    p_rel = _se3_inverse(est_poses[i_idx]) @ est_poses[j_idx]
    error = _se3_inverse(q_rel) @ p_rel
    trans = np.linalg.norm(error[:, :3, 3], axis=1)
    rot = np.linalg.norm(Rotation.from_matrix(error[:, :3, :3]).as_rotvec(), axis=1)
    return RpeResult(RpeDefinition.EVO, float(delta), RpeUnit.FRAMES, Statistics.of(trans),
                     Statistics.of(np.rad2deg(rot)), stamps[i_idx], trans, rot)


# --- everything at once -----------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class TrajectoryEvaluation:
    gt: Trajectory
    est: Trajectory
    ate: AteResult
    rpe_per_frame: RpeResult | None
    rpe_per_second: RpeResult | None
    notes: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        def side(t: Trajectory) -> dict[str, Any]:
            return {"source": t.source, "poses": len(t), "start_s": float(t.stamps[0]),
                    "duration_s": t.duration_s}

        return {"gt": side(self.gt), "est": side(self.est),
                "association": self.ate.matches.to_json(),
                "alignment": self.ate.alignment.to_json(),
                "ate": self.ate.translation_m.to_json(),
                "rpe": {"per_frame": self.rpe_per_frame.to_json() if self.rpe_per_frame else None,
                        "per_second": (self.rpe_per_second.to_json() if self.rpe_per_second
                                       else None)},
                "notes": list(self.notes)}


def evaluate_trajectories(gt: Trajectory, est: Trajectory, *,
                          max_diff_s: float = DEFAULT_MAX_DIFF_S, offset_s: float = 0.0,
                          association: AssociationMethod = AssociationMethod.TUM,
                          alignment: AlignmentMethod = AlignmentMethod.SE3,
                          rpe: RpeDefinition | None = None,
                          rpe_max_pairs: int = DEFAULT_RPE_MAX_PAIRS) -> TrajectoryEvaluation:
    """ATE and RPE per frame and per second; ``rpe`` defaults to the association's tool.

    An RPE that cannot be computed (too short a trajectory) is left out with a note; the ATE
    cannot be, and raises.
    """
    if not math.isfinite(offset_s):
        raise EvaluationError(f"--offset must be a number of seconds, not {offset_s}")
    definition = rpe or RpeDefinition(association.value)
    matches = associate(gt, est, max_diff_s=max_diff_s, offset_s=offset_s, method=association)
    ate = absolute_trajectory_error(gt, est, matches, alignment)
    notes: list[str] = []
    per_frame: RpeResult | None = None
    per_second: RpeResult | None = None
    try:
        if definition is RpeDefinition.EVO:
            est_poses = ate.alignment.apply_poses(est.matrices()[matches.est_index])
            gt_poses = gt.matrices()[matches.gt_index]
            per_frame = relative_pose_error_evo(gt_poses, est_poses, est.stamps[matches.est_index],
                                                source=f"{gt.source} and {est.source}")
        else:
            per_frame = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.FRAMES,
                                                offset_s=offset_s, scale=ate.alignment.scale,
                                                max_pairs=rpe_max_pairs)
    except EvaluationError as err:
        notes.append(str(err))
    try:
        per_second = relative_pose_error_tum(gt, est, delta=1.0, unit=RpeUnit.SECONDS,
                                             offset_s=offset_s, scale=ate.alignment.scale,
                                             max_pairs=rpe_max_pairs)
    except EvaluationError as err:
        notes.append(str(err))
    return TrajectoryEvaluation(gt, est, ate, per_frame, per_second, tuple(notes))
