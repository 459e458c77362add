"""RGB-D visual odometry: ORB features, 3D-2D PnP with RANSAC against a local map of keyframes.

Each frame's ORB keypoints are matched to the 3-D points of the last few keyframes (back-projected
from their depth), the camera pose is solved by PnP inside RANSAC from the wheel odometry's
prediction and refined on the inliers. A solution far from the prediction or with too few inliers
counts as lost: the pose then follows the wheel odometry until tracking recovers, against the
local map or against a new keyframe anchored at the odometry's pose. New keyframes are taken
when the camera has moved or turned enough, or when too few map points are still seen.

Everything is a pure function of the frames and odometry given, in order: OpenCV's RANSAC draws
from a fixed seed, so a replay computes the same poses to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from objnav.messages.convert import Intrinsics
from objnav.slam.errors import SlamError
from objnav.slam.geometry import (
    Matrix,
    backproject,
    camera_in_base,
    invert,
    onto_ground_plane,
    planar,
    rotation_angle,
    transform_points,
    yaw_of,
)


class TrackingStatus(Enum):
    INITIALISED = "initialised"  # the first frame: its pose defines the map frame
    TRACKING = "tracking"
    LOST = "lost"  # the pose follows the wheel odometry
    RECOVERED = "recovered"  # tracking again after being lost


@dataclass(frozen=True)
class SlamConfig:
    features: int = 600  # ORB keypoints per frame at 320x240; scaled with the image area
    fast_threshold: int = 12
    pyramid_levels: int = 4
    ratio_test: float = 0.8
    max_hamming: int = 64
    min_depth_m: float = 0.3
    max_depth_m: float = 6.0
    reprojection_px: float = 2.5  # at 320 px wide; scaled with the width
    ransac_iterations: int = 200
    # Matches further than this (px at 320 wide) from where the predicted pose puts them are dropped.
    gate_px: float = 30.0
    min_inliers: int = 20
    # A solution further than this from the odometry's prediction is a mismatch, not motion.
    max_jump_m: float = 0.1
    max_jump_rad: float = 0.1
    keyframe_distance_m: float = 0.3
    keyframe_angle_rad: float = math.radians(20.0)
    keyframe_min_inliers: int = 40
    local_map_keyframes: int = 3
    # Older keyframes within this distance and angle of the predicted pose join the local map.
    revisit_keyframes: int = 3
    revisit_distance_m: float = 1.0
    revisit_angle_rad: float = math.radians(30.0)
    # Frames lost in a row before a new keyframe is anchored at the odometry's pose.
    reanchor_after: int = 3
    ground_plane: bool = True  # the robot drives on a floor: keep z, roll and pitch at zero
    # Online calibration of the wheel odometry's scales (turns, distances) while tracking.
    calibrate_odometry: bool = True
    calibration_min_turn_rad: float = 0.05
    calibration_min_move_m: float = 0.02
    calibration_min_evidence_rad2: float = 0.5
    calibration_min_evidence_m2: float = 0.05
    calibration_bounds: tuple[float, float] = (0.8, 1.2)
    calibration_min_inliers: int = 20  # fixes with fewer inliers do not teach the calibration
    # Fusion of each visual fix with the odometry's prediction (a scalar Kalman update per axis).
    # Odometry noise per step: a floor plus a share of the step; a fix's noise shrinks with the
    # square root of its inliers. Off: the visual fix replaces the prediction.
    fuse_odometry: bool = True
    odometry_noise_m: float = 0.002
    odometry_noise_per_m: float = 0.03
    odometry_noise_rad: float = 0.002
    odometry_noise_per_rad: float = 0.04
    fix_noise_m: float = 0.15  # at one inlier; divided by sqrt(inliers)
    fix_noise_rad: float = 0.1
    camera_height_m: float = 0.8
    camera_pitch_rad: float = 0.26

    def __post_init__(self) -> None:
        if self.features < 50:
            raise SlamError(f"slam.features must be at least 50, got {self.features}")
        if self.min_inliers < 6:
            raise SlamError(f"slam.min_inliers must be at least 6 (PnP), got {self.min_inliers}")
        if not 0 < self.min_depth_m < self.max_depth_m:
            raise SlamError(f"slam depth range {self.min_depth_m}..{self.max_depth_m} m is empty")


@dataclass(frozen=True)
class Keyframe:
    index: int
    stamp_ns: int
    camera_pose: Matrix  # map_T_camera
    points: npt.NDArray[np.float64]  # (M, 3) map-frame points of its keypoints
    descriptors: npt.NDArray[np.uint8]  # (M, 32) ORB descriptors of those points


@dataclass(frozen=True)
class TrackResult:
    stamp_ns: int
    status: TrackingStatus
    camera_pose: Matrix  # map_T_camera
    base_pose: Matrix  # map_T_base
    matches: int
    inliers: int
    keyframe: Keyframe | None  # the keyframe this frame became, if it did


@dataclass
class _State:
    base_pose: Matrix | None = None
    odom: Matrix | None = None
    keyframes: list[Keyframe] = field(default_factory=list)
    lost_frames: int = 0
    lost: bool = False
    calibration: _OdometryCalibration = field(default_factory=lambda: _OdometryCalibration())
    # Variances of the pose estimate (m^2 per axis, rad^2), grown by odometry steps and shrunk
    # by visual fixes: how much a new fix should move the estimate.
    position_variance: float = 0.0
    heading_variance: float = 0.0


@dataclass
class _OdometryCalibration:
    """Least-squares scale of the wheel odometry's turns and distances against the visual
    odometry's, from frames tracked back to back: wheels slip and their radii are off by a few
    per cent, which is what a lost stretch through a turn otherwise carries into the map."""

    turn_product: float = 0.0  # sum of visual turn x odometry turn
    turn_square: float = 0.0
    move_product: float = 0.0
    move_square: float = 0.0

    def observe(self, odometry_step: Matrix, visual_step: Matrix, config: SlamConfig) -> None:
        turn_o, turn_v = yaw_of(odometry_step), yaw_of(visual_step)
        if abs(turn_o) > config.calibration_min_turn_rad:
            self.turn_product += turn_v * turn_o
            self.turn_square += turn_o * turn_o
        move_o = float(np.hypot(odometry_step[0, 3], odometry_step[1, 3]))
        move_v = float(np.hypot(visual_step[0, 3], visual_step[1, 3]))
        if move_o > config.calibration_min_move_m:
            self.move_product += move_v * move_o
            self.move_square += move_o * move_o

    def scales(self, config: SlamConfig) -> tuple[float, float]:
        """(distance scale, turn scale), 1 until there is enough evidence, within the bounds."""
        low, high = config.calibration_bounds
        move = (self.move_product / self.move_square
                if self.move_square > config.calibration_min_evidence_m2 else 1.0)
        turn = (self.turn_product / self.turn_square
                if self.turn_square > config.calibration_min_evidence_rad2 else 1.0)
        return min(high, max(low, move)), min(high, max(low, turn))


class RgbdOdometry:
    """Tracks the camera over a stream of registered RGB-D frames."""

    def __init__(self, config: SlamConfig | None = None) -> None:
        self.config = config or SlamConfig()
        self._camera_in_base = camera_in_base(self.config.camera_height_m,
                                              self.config.camera_pitch_rad)
        self._base_in_camera = invert(self._camera_in_base)
        self._orb: Any = None
        self._orb_area = 0
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
        self._state = _State()

    @property
    def keyframes(self) -> tuple[Keyframe, ...]:
        return tuple(self._state.keyframes)

    def track(self, stamp_ns: int, rgb: npt.NDArray[np.uint8], depth_mm: npt.NDArray[np.uint16],
              intrinsics: Intrinsics, odom: Matrix | None = None) -> TrackResult:
        """The pose of this frame; ``odom`` is the wheel odometry's odom_T_base at its stamp."""
        if rgb.shape[:2] != depth_mm.shape[:2]:
            raise SlamError(f"colour {rgb.shape[1]}x{rgb.shape[0]} and depth "
                            f"{depth_mm.shape[1]}x{depth_mm.shape[0]} are not registered")
        state = self._state
        keypoints, descriptors = self._features(rgb)
        predicted = self._predict(odom)
        previous_odom, previous_pose, was_lost = state.odom, state.base_pose, state.lost
        state.odom = odom
        if state.base_pose is None:
            return self._finish(stamp_ns, TrackingStatus.INITIALISED, predicted, 0, 0,
                                keypoints, descriptors, depth_mm, intrinsics, force_keyframe=True)
        matches, solved, inliers = self._solve(keypoints, descriptors, predicted, intrinsics)
        if solved is None:
            state.lost_frames += 1
            state.lost = True
            reanchor = state.lost_frames >= self.config.reanchor_after
            return self._finish(stamp_ns, TrackingStatus.LOST, predicted, matches, inliers,
                                keypoints, descriptors, depth_mm, intrinsics, force_keyframe=reanchor)
        status = TrackingStatus.RECOVERED if state.lost else TrackingStatus.TRACKING
        state.lost, state.lost_frames = False, 0
        if (self.config.calibrate_odometry and not was_lost and odom is not None
                and inliers >= self.config.calibration_min_inliers
                and previous_odom is not None and previous_pose is not None):
            state.calibration.observe(invert(previous_odom) @ odom, invert(previous_pose) @ solved,
                                      self.config)
        if self.config.fuse_odometry and odom is not None and self.config.ground_plane:
            solved = self._fuse(predicted, solved, inliers)
        return self._finish(stamp_ns, status, solved, matches, inliers, keypoints, descriptors,
                            depth_mm, intrinsics, force_keyframe=False)

    # -- steps --------------------------------------------------------------------------------

    def _features(self, rgb: npt.NDArray[np.uint8]) -> tuple[tuple[cv2.KeyPoint, ...],
                                                               npt.NDArray[np.uint8] | None]:
        area = rgb.shape[0] * rgb.shape[1]
        if self._orb is None or area != self._orb_area:
            config = self.config
            features = round(config.features * max(1.0, area / (320 * 240)))
            self._orb = cv2.ORB.create(nfeatures=features, scaleFactor=1.2,
                                        nlevels=config.pyramid_levels, edgeThreshold=15,
                                        patchSize=15, fastThreshold=config.fast_threshold)
            self._orb_area = area
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb
        keypoints, descriptors = self._orb.detectAndCompute(gray, None)
        if descriptors is None:
            return tuple(keypoints), None
        return tuple(keypoints), np.asarray(descriptors, dtype=np.uint8)

    def _predict(self, odom: Matrix | None) -> Matrix:
        """map_T_base now: the last pose moved by the odometry's motion since the last frame."""
        state = self._state
        if state.base_pose is None:
            return np.eye(4)
        if odom is None or state.odom is None:
            return state.base_pose
        step = invert(state.odom) @ odom
        config = self.config
        moved = float(np.hypot(step[0, 3], step[1, 3]))
        state.position_variance += (config.odometry_noise_m + config.odometry_noise_per_m * moved) ** 2
        state.heading_variance += (config.odometry_noise_rad
                                   + config.odometry_noise_per_rad * abs(yaw_of(step))) ** 2
        if self.config.calibrate_odometry:
            move, turn = state.calibration.scales(self.config)
            step = planar(float(step[0, 3]) * move, float(step[1, 3]) * move, yaw_of(step) * turn)
        return np.asarray(state.base_pose @ step)

    def _fuse(self, predicted: Matrix, fix: Matrix, inliers: int) -> Matrix:
        """The prediction moved toward the visual fix by the Kalman gain of each axis."""
        state, config = self._state, self.config
        fix_position = (config.fix_noise_m ** 2) / inliers
        fix_heading = (config.fix_noise_rad ** 2) / inliers
        gain_position = state.position_variance / (state.position_variance + fix_position)
        gain_heading = state.heading_variance / (state.heading_variance + fix_heading)
        state.position_variance *= 1.0 - gain_position
        state.heading_variance *= 1.0 - gain_heading
        offset = invert(predicted) @ fix
        return np.asarray(predicted @ planar(float(offset[0, 3]) * gain_position,
                                             float(offset[1, 3]) * gain_position,
                                             yaw_of(offset) * gain_heading))

    def _solve(self, keypoints: tuple[cv2.KeyPoint, ...], descriptors: npt.NDArray[np.uint8] | None,
               predicted: Matrix, intrinsics: Intrinsics) -> tuple[int, Matrix | None, int]:
        """(matches, map_T_base or None when lost, inliers)."""
        config = self.config
        if descriptors is None or len(keypoints) < config.min_inliers:
            return 0, None, 0
        object_points, image_points = self._correspondences(keypoints, descriptors, predicted)
        object_points, image_points = self._gate(object_points, image_points, predicted, intrinsics)
        matches = len(object_points)
        if matches < config.min_inliers:
            return matches, None, 0
        camera = np.asarray(intrinsics.matrix, dtype=np.float64)
        error_px = config.reprojection_px * intrinsics.width / 320.0
        # Minimal P3P samples: the fewest points per hypothesis, so the most all-inlier draws.
        ok, rvec, tvec, inlier_index = cv2.solvePnPRansac(
            object_points, image_points, camera, None, iterationsCount=config.ransac_iterations,
            reprojectionError=error_px, confidence=0.999, flags=cv2.SOLVEPNP_AP3P)
        inliers = 0 if inlier_index is None else len(inlier_index)
        if not ok or inliers < config.min_inliers:
            return matches, None, inliers
        chosen = inlier_index.reshape(-1)
        refined = cv2.solvePnPRefineLM(object_points[chosen], image_points[chosen], camera,
                                       None, rvec, tvec)
        camera_from_map = np.eye(4)
        camera_from_map[:3, :3] = np.asarray(cv2.Rodrigues(np.asarray(refined[0]))[0])
        camera_from_map[:3, 3] = np.asarray(refined[1]).reshape(3)
        base = invert(camera_from_map) @ self._base_in_camera
        if config.ground_plane:
            base = onto_ground_plane(base)
        jump = invert(predicted) @ base
        if (float(np.linalg.norm(jump[:3, 3])) > config.max_jump_m
                or rotation_angle(jump) > config.max_jump_rad):
            return matches, None, inliers
        return matches, np.asarray(base), inliers

    def _gate(self, object_points: npt.NDArray[np.float64], image_points: npt.NDArray[np.float64],
              predicted: Matrix, intrinsics: Intrinsics) -> tuple[npt.NDArray[np.float64],
                                                                  npt.NDArray[np.float64]]:
        """Matches whose map point projects near its keypoint from the predicted pose. Repeated
        textures (tiles, weaves) give many descriptor matches that are wrong; the odometry's
        prediction tells them apart. When too few pass (a poor prediction), all are kept."""
        if len(object_points) == 0:
            return object_points, image_points
        camera_from_map = invert(predicted @ self._camera_in_base)
        optical = transform_points(camera_from_map, object_points)
        ahead = optical[:, 2] > 0.05
        depth = np.where(ahead, optical[:, 2], 1.0)
        u = intrinsics.fx * optical[:, 0] / depth + intrinsics.cx
        v = intrinsics.fy * optical[:, 1] / depth + intrinsics.cy
        gate = self.config.gate_px * intrinsics.width / 320.0
        near = ahead & (np.hypot(u - image_points[:, 0], v - image_points[:, 1]) < gate)
        if int(near.sum()) < self.config.min_inliers:
            return object_points, image_points
        return object_points[near], image_points[near]

    def _local_map(self, predicted: Matrix) -> list[Keyframe]:
        """The latest keyframes and the older ones that saw this place from about this heading:
        matching against those bounds the drift when the robot comes back."""
        config = self.config
        keyframes = self._state.keyframes
        recent = keyframes[-config.local_map_keyframes:]
        camera = predicted @ self._camera_in_base
        nearby = []
        for keyframe in keyframes[:-config.local_map_keyframes]:
            offset = invert(keyframe.camera_pose) @ camera
            distance = float(np.linalg.norm(offset[:3, 3]))
            angle = rotation_angle(offset)
            if distance < config.revisit_distance_m and angle < config.revisit_angle_rad:
                nearby.append((distance + angle, keyframe.index, keyframe))
        nearby.sort(key=lambda item: (item[0], item[1]))
        return [k for _, _, k in nearby[:config.revisit_keyframes]] + list(recent)

    def _correspondences(self, keypoints: tuple[cv2.KeyPoint, ...],
                         descriptors: npt.NDArray[np.uint8],
                         predicted: Matrix) -> tuple[npt.NDArray[np.float64],
                                                                       npt.NDArray[np.float64]]:
        """Map points and pixels matched with the ratio test, keyframe by keyframe (one 3-D point
        seen by two keyframes would fail a ratio test over both); per keypoint the best match."""
        config = self.config
        best: dict[int, tuple[int, npt.NDArray[np.float64]]] = {}
        for keyframe in self._local_map(predicted):
            if len(keyframe.descriptors) < 2:
                continue
            for pair in self._matcher.knnMatch(descriptors, keyframe.descriptors, k=2):
                if len(pair) < 2:
                    continue
                first, second = pair
                if (first.distance > config.max_hamming
                        or first.distance >= config.ratio_test * second.distance):
                    continue
                previous = best.get(first.queryIdx)
                if previous is None or first.distance < previous[0]:
                    best[first.queryIdx] = (int(first.distance), keyframe.points[first.trainIdx])
        order = sorted(best)
        if not order:
            return np.zeros((0, 3)), np.zeros((0, 2))
        object_points = np.array([best[i][1] for i in order], dtype=np.float64)
        image_points = np.array([keypoints[i].pt for i in order], dtype=np.float64)
        return object_points, image_points

    def _finish(self, stamp_ns: int, status: TrackingStatus, base_pose: Matrix, matches: int,
                inliers: int, keypoints: tuple[cv2.KeyPoint, ...],
                descriptors: npt.NDArray[np.uint8] | None, depth_mm: npt.NDArray[np.uint16],
                intrinsics: Intrinsics, force_keyframe: bool) -> TrackResult:
        state = self._state
        state.base_pose = base_pose
        camera_pose = np.asarray(base_pose @ self._camera_in_base)
        keyframe = None
        wanted = status is not TrackingStatus.LOST and self._wants_keyframe(camera_pose, inliers)
        if force_keyframe or wanted:
            keyframe = self._make_keyframe(stamp_ns, camera_pose, keypoints, descriptors, depth_mm,
                                           intrinsics)
            if keyframe is not None:
                state.keyframes.append(keyframe)
                state.lost_frames = 0
        return TrackResult(stamp_ns, status, camera_pose, base_pose, matches, inliers, keyframe)

    def _wants_keyframe(self, camera_pose: Matrix, inliers: int) -> bool:
        if not self._state.keyframes:
            return True
        config = self.config
        moved = invert(self._state.keyframes[-1].camera_pose) @ camera_pose
        return (float(np.linalg.norm(moved[:3, 3])) > config.keyframe_distance_m
                or rotation_angle(moved) > config.keyframe_angle_rad
                or inliers < config.keyframe_min_inliers)

    def _make_keyframe(self, stamp_ns: int, camera_pose: Matrix, keypoints: tuple[cv2.KeyPoint, ...],
                       descriptors: npt.NDArray[np.uint8] | None, depth_mm: npt.NDArray[np.uint16],
                       intrinsics: Intrinsics) -> Keyframe | None:
        if descriptors is None or not keypoints:
            return None
        pixels = np.array([k.pt for k in keypoints], dtype=np.float64)
        depth, usable = self._keypoint_depths(pixels, depth_mm)
        if not np.any(usable):
            return None
        optical = backproject(pixels[usable, 0], pixels[usable, 1], depth[usable], intrinsics)
        index = self._state.keyframes[-1].index + 1 if self._state.keyframes else 0
        return Keyframe(index, stamp_ns, camera_pose, transform_points(camera_pose, optical),
                        np.ascontiguousarray(descriptors[usable]))

    def _keypoint_depths(self, pixels: npt.NDArray[np.float64], depth_mm: npt.NDArray[np.uint16]
                         ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """Depth at each keypoint, usable where its 3x3 neighbourhood agrees: corners often sit on
        depth edges, where the reading belongs to either side."""
        config = self.config
        rows, cols = depth_mm.shape
        u = np.clip(np.round(pixels[:, 0]).astype(np.intp), 1, cols - 2)
        v = np.clip(np.round(pixels[:, 1]).astype(np.intp), 1, rows - 2)
        offsets = np.array([-1, 0, 1])
        patch = depth_mm[(v[:, None, None] + offsets[None, :, None]),
                         (u[:, None, None] + offsets[None, None, :])].reshape(len(u), 9)
        patch_m = patch.astype(np.float64) / 1000.0
        centre = patch_m[:, 4]
        spread = patch_m.max(axis=1) - patch_m.min(axis=1)
        usable = ((patch.min(axis=1) > 0) & (centre >= config.min_depth_m)
                  & (centre <= config.max_depth_m) & (spread < 0.02 + 0.03 * centre))
        return centre, usable
