"""`objnav bench slam --real DIR`: the SLAM on a real RGB-D sequence (a TUM RGB-D folder), without
wheel odometry, next to two OpenCV baselines run in the same process on the same frames.

- objnav: ``RgbdOdometry(SlamConfig.real_sensor())`` on each frame, no odometry (its motion
  model predicts), and the mapping node on the keyframes it takes (a real run's mapping rule).
- ORB + PnP: OpenCV's ORB (1500 features) frame to frame, brute-force Hamming matches with
  cross-check, ``cv2.solvePnPRansac`` on the previous frame's depth; the relative poses chained.
- cv2.Odometry: OpenCV 5's dense RGB-D odometry (``OdometryType_RGB_DEPTH``) frame to frame.

Each is scored with ``objnav.evaluation`` (SE(3) alignment, TUM association 0.02 s, TUM RPE per
frame and per second) against the folder's ground truth, and timed per frame on one thread
(its CPU time, so that other work on the machine does not count).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt

from objnav.evaluation.errors import EvaluationError
from objnav.evaluation.metrics import TrajectoryEvaluation, evaluate_trajectories
from objnav.evaluation.trajectory import Trajectory
from objnav.mapping import Mapper, MappingConfig
from objnav.messages.convert import Intrinsics
from objnav.slam import RgbdOdometry, SlamConfig, TrackingStatus
from objnav.slam.geometry import Matrix, backproject, invert, pose_from_matrix
from recorders.errors import RecorderError
from recorders.folders import tum as folders_tum
from recorders.folders.camera import PRESETS, preset_named_in
from replay.errors import ReplayError
from replay.realrun import REAL_MAPPING_KEYFRAME_M, REAL_MAPPING_KEYFRAME_RAD

# The TUM benchmark's published calibration of its cameras (the importer's presets).
TUM_CAMERAS: dict[str, Intrinsics] = {
    preset.value: Intrinsics(model.width, model.height, model.fx, model.fy, model.cx, model.cy,
                             model.distortion if any(model.distortion) else ())
    for preset, model in PRESETS.items()
}
TUM_DEPTH_PER_M = 5000.0  # a TUM depth PNG's value per metre
ASSOCIATION_S = 0.02  # TUM's associate.py
ODOMETRY_AND_MAPPING_TARGET_MS = 33.0  # a 30 Hz camera's frame time
TARGET_RPE_DEG_PER_S = 2.0
TARGET_RPE_M_PER_S = 0.05
TARGET_ATE_M = 0.030
ORB_FEATURES = 1500


@dataclass(frozen=True)
class TumFrame:
    stamp_s: float
    rgb: Path
    depth: Path


@dataclass(frozen=True)
class TumSequence:
    folder: Path
    frames: tuple[TumFrame, ...]  # colour images with the nearest depth image, in stamp order
    groundtruth: Trajectory


def read_tum_folder(folder: Path, max_diff_s: float = ASSOCIATION_S) -> TumSequence:
    """A TUM RGB-D dataset folder, read as ``objnav import`` reads it, each colour image paired
    one to one with the nearest depth image within ``max_diff_s`` (TUM's associate.py)."""
    try:
        run = folders_tum.read_tum_folder(folder)
    except RecorderError as err:
        raise ReplayError(str(err)) from None
    depth = run.depth
    depth_stamps = np.array([image.stamp_ns for image in depth], dtype=np.int64)
    max_diff_ns = round(max_diff_s * 1e9)
    used: set[int] = set()
    frames = []
    for image in run.colour:
        if not len(depth_stamps):
            break
        i = int(np.argmin(np.abs(depth_stamps - image.stamp_ns)))
        if abs(int(depth_stamps[i]) - image.stamp_ns) <= max_diff_ns and i not in used:
            used.add(i)
            frames.append(TumFrame(image.stamp_ns / 1e9, image.path, depth[i].path))
    if len(frames) < 2:
        raise ReplayError(f"{folder}: {len(frames)} colour images with a depth image within "
                          f"{max_diff_s} s; the benchmark needs at least 2")
    if not run.poses:
        raise ReplayError(f"{folder}: no {folders_tum.GROUND_TRUTH}; the benchmark scores against it")
    groundtruth = Trajectory(
        np.array([p.stamp_ns / 1e9 for p in run.poses]),
        np.array([p.position for p in run.poses]),
        np.array([p.orientation for p in run.poses]), str(folder / folders_tum.GROUND_TRUTH))
    return TumSequence(folder, tuple(frames), groundtruth)


def camera_for(folder: Path, name: str | None) -> Intrinsics:
    """The camera ``name`` names, else the one the folder's name does (TUM's sequences are named
    rgbd_dataset_freiburgN_…)."""
    if name is None:
        found = preset_named_in(folder.resolve().name)
        if found is None:
            raise ReplayError(f"{folder}: its name says no TUM camera; give --camera "
                              f"({', '.join(TUM_CAMERAS)})")
        name = found.value
    if name not in TUM_CAMERAS:
        raise ReplayError(f"--camera {name}: not one of {', '.join(TUM_CAMERAS)}")
    return TUM_CAMERAS[name]


def _load(frame: TumFrame) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.uint16]]:
    colour = cv2.imread(str(frame.rgb), cv2.IMREAD_COLOR)
    raw = cv2.imread(str(frame.depth), cv2.IMREAD_UNCHANGED)
    if colour is None or raw is None or raw.dtype != np.uint16:
        bad = frame.rgb if colour is None else frame.depth
        raise ReplayError(f"{bad}: not a readable image (TUM: 8-bit colour, 16-bit depth PNG)")
    depth_mm = np.round(raw.astype(np.float64) * (1000.0 / TUM_DEPTH_PER_M)).astype(np.uint16)
    return np.asarray(cv2.cvtColor(colour, cv2.COLOR_BGR2RGB), dtype=np.uint8), depth_mm


# --- the estimators -----------------------------------------------------------------------------

class Estimator(Protocol):
    name: str
    lost: int  # frames it could not place (its pose then stays or is predicted)

    def track(self, stamp_s: float, rgb: npt.NDArray[np.uint8],
              depth_mm: npt.NDArray[np.uint16]) -> Matrix: ...


class ObjnavSlam:
    name = "objnav SLAM (no odometry)"

    def __init__(self, intrinsics: Intrinsics) -> None:
        self.intrinsics = intrinsics
        self.odometry = RgbdOdometry(SlamConfig.real_sensor())
        self.mapper = Mapper(MappingConfig(keyframe_distance_m=REAL_MAPPING_KEYFRAME_M,
                                           keyframe_angle_rad=REAL_MAPPING_KEYFRAME_RAD))
        self.lost = 0

    def track(self, stamp_s: float, rgb: npt.NDArray[np.uint8],
              depth_mm: npt.NDArray[np.uint16]) -> Matrix:
        result = self.odometry.track(round(stamp_s * 1e9), rgb, depth_mm, self.intrinsics)
        self.lost += result.status is TrackingStatus.LOST
        if (result.keyframe is not None and result.status is not TrackingStatus.LOST
                and self.mapper.wants(result.camera_pose)):
            self.mapper.integrate(depth_mm, self.intrinsics, result.camera_pose)
        return result.camera_pose


class OrbPnpBaseline:
    """Plain frame-to-frame ORB + PnP RANSAC on the previous frame's depth."""

    name = f"OpenCV ORB ({ORB_FEATURES}) + PnP RANSAC"

    def __init__(self, intrinsics: Intrinsics) -> None:
        self.camera = np.asarray(intrinsics.matrix, dtype=np.float64)
        self.intrinsics = intrinsics
        self.orb = cv2.ORB.create(nfeatures=ORB_FEATURES)
        self.matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
        self.pose = np.eye(4)
        self.previous: tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8]] | None = None
        self.lost = 0

    def track(self, stamp_s: float, rgb: npt.NDArray[np.uint8],
              depth_mm: npt.NDArray[np.uint16]) -> Matrix:
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
        keypoints, descriptors = self.orb.detectAndCompute(gray, None)
        pixels = np.array([k.pt for k in keypoints], dtype=np.float64).reshape(-1, 2)
        if self.previous is not None and descriptors is not None:
            points, previous_descriptors = self.previous
            usable = np.isfinite(points[:, 2])
            matches = self.matcher.match(previous_descriptors, descriptors)
            pairs = [(m.queryIdx, m.trainIdx) for m in matches if usable[m.queryIdx]]
            moved = False
            if len(pairs) >= 6:
                query, train = (np.array(side) for side in zip(*pairs, strict=True))
                ok, rvec, tvec, inliers = cv2.solvePnPRansac(points[query], pixels[train],
                                                             self.camera, None)
                if ok and inliers is not None and len(inliers) >= 6:
                    step = np.eye(4)  # current camera from previous camera
                    step[:3, :3] = cv2.Rodrigues(rvec)[0]
                    step[:3, 3] = np.asarray(tvec).reshape(3)
                    self.pose = self.pose @ invert(step)
                    moved = True
            self.lost += not moved
        if descriptors is not None:
            u = np.clip(np.round(pixels[:, 0]).astype(np.intp), 0, depth_mm.shape[1] - 1)
            v = np.clip(np.round(pixels[:, 1]).astype(np.intp), 0, depth_mm.shape[0] - 1)
            depth = depth_mm[v, u].astype(np.float64) / 1000.0
            depth[depth <= 0] = np.nan
            self.previous = (backproject(pixels[:, 0], pixels[:, 1], depth, self.intrinsics),
                             np.asarray(descriptors, dtype=np.uint8))
        return self.pose.copy()


class CvOdometryBaseline:
    """OpenCV 5's dense RGB-D odometry, frame to frame."""

    name = "OpenCV 5 cv2.Odometry RGB_DEPTH"

    def __init__(self, intrinsics: Intrinsics) -> None:
        settings = cv2.OdometrySettings()
        settings.setCameraMatrix(np.asarray(intrinsics.matrix, dtype=np.float32))
        self.odometry = cv2.Odometry(cv2.OdometryType_RGB_DEPTH, settings,
                                     cv2.OdometryAlgoType_COMMON)
        self.pose = np.eye(4)
        self.previous: tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32]] | None = None
        self.lost = 0

    def track(self, stamp_s: float, rgb: npt.NDArray[np.uint8],
              depth_mm: npt.NDArray[np.uint16]) -> Matrix:
        gray = np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), dtype=np.uint8)
        depth = np.asarray(depth_mm, dtype=np.float32) / np.float32(1000.0)
        if self.previous is not None:
            ok, transform = self.odometry.compute(self.previous[1], self.previous[0], depth, gray)
            if ok:  # transform maps the previous frame's points into this frame's
                self.pose = self.pose @ invert(np.asarray(transform, dtype=np.float64))
            self.lost += not ok
        self.previous = (gray, depth)
        return self.pose.copy()


# --- the run --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RealScore:
    name: str
    evaluation: TrajectoryEvaluation
    ms_per_frame: float
    lost: int

    @property
    def rpe_deg_per_s(self) -> float:
        second = self.evaluation.rpe_per_second
        return second.rotation_deg.rmse if second is not None else math.nan

    @property
    def rpe_m_per_s(self) -> float:
        second = self.evaluation.rpe_per_second
        return second.translation_m.rmse if second is not None else math.nan


@contextmanager
def _one_thread() -> Iterator[None]:
    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def run_real(sequence: TumSequence, intrinsics: Intrinsics) -> list[RealScore]:
    """Every estimator over the sequence's frames (each frame read once, fed to all three)."""
    estimators: list[Estimator] = [ObjnavSlam(intrinsics), OrbPnpBaseline(intrinsics),
                                   CvOdometryBaseline(intrinsics)]
    poses: list[list[Matrix]] = [[] for _ in estimators]
    seconds = [0.0 for _ in estimators]
    with _one_thread():
        for frame in sequence.frames:
            rgb, depth_mm = _load(frame)
            for k, estimator in enumerate(estimators):
                # CPU time of this one thread: the cost on one core, whatever else the machine runs.
                start = time.process_time()
                poses[k].append(estimator.track(frame.stamp_s, rgb, depth_mm))
                seconds[k] += time.process_time() - start
    stamps = [f.stamp_s for f in sequence.frames]
    scores = []
    for estimator, track, spent in zip(estimators, poses, seconds, strict=True):
        published = [pose_from_matrix(p) for p in track]
        estimate = Trajectory.from_samples(stamps, [p.position for p in published],
                                           [p.orientation for p in published], estimator.name)
        try:
            evaluation = evaluate_trajectories(sequence.groundtruth, estimate,
                                               max_diff_s=ASSOCIATION_S)
        except EvaluationError as err:
            raise ReplayError(f"{sequence.folder}: {err}") from None
        scores.append(RealScore(estimator.name, evaluation,
                                1000 * spent / len(sequence.frames), estimator.lost))
    return scores


def _ratio(value: float, other: float) -> str:
    return f"{value / other:.2f}" if other > 0 else "-"


def real_bench_lines(folder: Path, camera: str | None = None) -> list[str]:
    sequence = read_tum_folder(folder)
    intrinsics = camera_for(folder, camera)
    scores = run_real(sequence, intrinsics)
    lines = [f"{folder}: {len(sequence.frames)} frames {intrinsics.width}x{intrinsics.height}, "
             f"ground truth {len(sequence.groundtruth)} poses; no wheel odometry; SE(3) "
             f"alignment, TUM association {ASSOCIATION_S} s; CPU time on one thread",
             "estimate                          ATE m   RPE/frame m  RPE/frame deg  "
             "RPE/s m  RPE/s deg  lost  ms/frame"]
    for score in scores:
        frame = score.evaluation.rpe_per_frame
        lines.append(
            f"{score.name:<32}  {score.evaluation.ate.translation_m.rmse:<6.4f}  "
            f"{frame.translation_m.rmse if frame else math.nan:<11.4f}  "
            f"{frame.rotation_deg.rmse if frame else math.nan:<13.3f}  "
            f"{score.rpe_m_per_s:<7.4f}  {score.rpe_deg_per_s:<9.3f}  {score.lost:<4}  "
            f"{score.ms_per_frame:.1f}")
    ours = scores[0]
    for baseline in scores[1:]:
        lines.append(
            f"objnav / {baseline.name}: RPE/s rotation {_ratio(ours.rpe_deg_per_s, baseline.rpe_deg_per_s)}, "
            f"translation {_ratio(ours.rpe_m_per_s, baseline.rpe_m_per_s)}, ATE "
            f"{_ratio(ours.evaluation.ate.translation_m.rmse, baseline.evaluation.ate.translation_m.rmse)}, "
            f"time {_ratio(ours.ms_per_frame, baseline.ms_per_frame)}")
    lines.append(
        f"objnav against the targets: RPE/s {ours.rpe_deg_per_s:.2f} deg/s "
        f"({_ratio(ours.rpe_deg_per_s, TARGET_RPE_DEG_PER_S)} of {TARGET_RPE_DEG_PER_S:g}), "
        f"{ours.rpe_m_per_s:.3f} m/s ({_ratio(ours.rpe_m_per_s, TARGET_RPE_M_PER_S)} of "
        f"{TARGET_RPE_M_PER_S:g}), ATE {ours.evaluation.ate.translation_m.rmse:.3f} m "
        f"({_ratio(ours.evaluation.ate.translation_m.rmse, TARGET_ATE_M)} of {TARGET_ATE_M:g}); "
        f"odometry + mapping {ours.ms_per_frame:.1f} ms per frame "
        f"({_ratio(ours.ms_per_frame, ODOMETRY_AND_MAPPING_TARGET_MS)} of the "
        f"{ODOMETRY_AND_MAPPING_TARGET_MS:g} ms target)")
    return lines
