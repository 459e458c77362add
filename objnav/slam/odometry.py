"""RGB-D visual odometry: ORB features, 3D-2D PnP with RANSAC against a local map of keyframes.

Each frame's ORB keypoints are matched to the 3-D points of the last few keyframes (back-projected
from their depth), the camera pose is solved by PnP inside RANSAC and refined on the inliers
(OpenCV's LM, then, where configured, Gauss-Newton on the reprojection and the frame's own depth).
The prediction the matches are gated by comes from the wheel odometry, or, without one, from a
constant-velocity motion model of the last fixes. A solution with too few inliers, or far from
the wheel odometry's prediction, counts as lost: the pose then follows the prediction until
tracking recovers, against the local map or against a new keyframe anchored at the predicted
pose. New keyframes are taken when the camera has moved or turned enough, or when too few map
points are still seen.

``SlamConfig()`` is sized for the simulated wheeled robot (320x240, a 10 m depth camera, the
floor plane); ``SlamConfig.real_sensor()`` for real RGB-D cameras (Kinect, RealSense: 640x480,
30 Hz, hand-held or on a robot, depth usable to 8-10 m).

Everything is a pure function of the frames and odometry given, in order: OpenCV's RANSAC draws
from a fixed seed, so a replay computes the same poses to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum, IntEnum
from functools import cached_property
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
from objnav.slam.matching import Packed, compiled_kernel, nearest_two, pack


class TrackingStatus(Enum):
    INITIALISED = "initialised"  # the first frame: its pose defines the map frame
    TRACKING = "tracking"
    LOST = "lost"  # the pose follows the wheel odometry
    RECOVERED = "recovered"  # tracking again after being lost


class Prior(Enum):
    """Where a frame's predicted pose came from."""

    ODOMETRY = "odometry"  # the wheel odometry's motion since the last frame
    MOTION_MODEL = "motion model"  # the last fixes' velocity, kept constant
    NONE = "none"  # nothing known: the last pose


class SlamRevision(IntEnum):
    """The simulated robot's SLAM settings (``SlamConfig.simulated``), by revision: a sim log
    records the one it ran with (its configuration lacking it: ORIGINAL), so that it replays as
    it was."""

    ORIGINAL = 0
    # Gauss-Newton refinement on the reprojection and the frame's depth: over a 60 degree view
    # the reprojection alone leaves the distance along the view loose (1-3 % of each step,
    # chained keyframe to keyframe), the depth pins it. A keyframe every 10 degrees of turn,
    # not 20: turning in place at full speed (15 degrees a frame), the frame after the last
    # one within 20 degrees was up to 35 degrees from its keyframe, too few true matches were
    # left, and the lost frames took the odometry's turn scale error into the heading. Fixes
    # up to 0.2 m and 0.2 rad from the odometry's prediction are taken, not counted lost:
    # back at older keyframes, a drift of over 0.1 m is corrected instead of kept. The refined
    # fixes weigh about twice as much against the odometry (fix noise 0.08 m and 0.05 rad at
    # one inlier, not 0.15 and 0.1).
    DEPTH_REFINED = 1
    # The refinement's depth residual weighs less where the depth changes fast across the
    # keypoint (depth_spread_share 1: the 3x3 neighbourhood's spread added in quadrature to the
    # sensor's noise). A wall followed at 0.3-0.5 m is seen at a grazing angle: its depth a
    # pixel over differs by centimetres, the keypoint lies up to half a pixel from where its
    # depth is read, and at the sensor's noise alone (1 mm there) those residuals outweighed the
    # reprojection. Chained keyframe to keyframe, that turned a traversal's turns by up to 5
    # degrees in 250 s (SLAM ATE up to 13.6 cm, worse than the wheel odometry's); replayed
    # offline on 12 logged episodes, ATE RMSE mean 7.9 -> 3.3 cm, max 18.8 -> 5.9 cm.
    DEPTH_SPREAD = 2


LATEST_SLAM = SlamRevision.DEPTH_SPREAD


@dataclass(frozen=True)
class SlamConfig:
    features: int = 600  # ORB keypoints per frame at 320x240; scaled with the image area
    fast_threshold: int = 12
    pyramid_levels: int = 4
    patch_size: int = 15  # ORB's descriptor patch (and border), px at the keypoint's level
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
    # The mount in full: base_T_camera as 16 row-major values (a real robot's /tf_static);
    # empty: a camera at camera_height_m, pitched down by camera_pitch_rad, on the base's axis.
    camera_mount: tuple[float, ...] = ()
    # Keypoints undistorted by the camera's distortion coefficients (camera_info's D) when it
    # has them.
    undistort: bool = True
    # Without wheel odometry: predict from the velocity of the last two fixes (off: the last pose).
    motion_model: bool = True
    # Gauss-Newton refinement after OpenCV's LM: Huber-weighted reprojection of the matches within
    # reprojection_px of the LM pose, and, where the frame has depth at the keypoint, the depth
    # (its noise grows with the square of the distance, as a structured-light or stereo sensor's).
    # 0 iterations: LM on the RANSAC inliers only.
    refine_iterations: int = 0
    depth_noise_per_m2: float = 0.003
    # The depth residual's noise also grows with how much the depth changes across the keypoint's
    # 3x3 neighbourhood (this share of its spread, added in quadrature): on a wall seen at a
    # grazing angle the reading a pixel away is centimetres off, and the keypoint lies within a
    # pixel of where its depth is read. 0: the sensor's noise alone.
    depth_spread_share: float = 0.0
    # With the motion model predicting (no wheel odometry), the refinement also holds the
    # camera's position to the predicted one, to within a * dt^2 / 2: how far an acceleration
    # a that the constant-velocity model does not know moves it in the dt since the last frame.
    # A hand-held or robot camera turns fast, but its position changes smoothly; over a narrow
    # field of view a pan and a sideways move look alike, and the reprojection alone trades a
    # degree of turn for a centimetre of translation. The orientation has no prior. 0: off.
    motion_prior_acceleration_m_s2: float = 0.0

    @classmethod
    def real_sensor(cls, **changes: Any) -> SlamConfig:
        """Sized for a real RGB-D camera at 640x480 and 30 Hz (Kinect, RealSense), hand-held or
        on a robot: depth used to 10 m (they read to 8-10 m, and correct matches often lie at
        6-8 m); no floor plane; wider jump gates against wheel odometry (30 Hz frames under
        wheel slip); 1000 features; RANSAC long enough for a blurred frame's low inlier share
        (it stops early on a good one), and a fix on 15 inliers rather than none; refinement on
        depth; keypoints undistorted (camera_info's D). Every fix becomes the reference
        for the next frame (frame to frame): fast hand-held turns blur and skew consecutive
        frames alike, and an older keyframe seen through them gives a worse fix than the last
        frame does; the mapping takes its own keyframes from these by motion."""
        values: dict[str, Any] = dict(
            features=250, fast_threshold=10, pyramid_levels=6, max_depth_m=10.0,
            reprojection_px=1.5, gate_px=20.0, ransac_iterations=1000, max_jump_m=0.25,
            max_jump_rad=0.25, keyframe_distance_m=0.0, keyframe_angle_rad=0.0,
            keyframe_min_inliers=0, min_inliers=15, local_map_keyframes=1, revisit_keyframes=0,
            ground_plane=False, camera_height_m=0.0, camera_pitch_rad=0.0, refine_iterations=5,
            motion_prior_acceleration_m_s2=1.25)
        # depth_spread_share stays 0 here: on the TUM fr1_rpy frames 1 gave ATE 2.4 against
        # 2.1 cm.
        values.update(changes)
        return cls(**values)

    @classmethod
    def simulated(cls, revision: SlamRevision = LATEST_SLAM, **changes: Any) -> SlamConfig:
        """The simulated robot's SLAM as of ``revision`` (see SlamRevision)."""
        values: dict[str, Any] = {}
        if revision >= SlamRevision.DEPTH_REFINED:
            values.update(refine_iterations=5, keyframe_angle_rad=math.radians(10.0),
                          max_jump_m=0.2, max_jump_rad=0.2, fix_noise_m=0.08, fix_noise_rad=0.05)
        if revision >= SlamRevision.DEPTH_SPREAD:
            values.update(depth_spread_share=1.0)
        values.update(changes)
        return cls(**values)

    def __post_init__(self) -> None:
        if self.features < 50:
            raise SlamError(f"slam.features must be at least 50, got {self.features}")
        if self.min_inliers < 6:
            raise SlamError(f"slam.min_inliers must be at least 6 (PnP), got {self.min_inliers}")
        if not 0 < self.min_depth_m < self.max_depth_m:
            raise SlamError(f"slam depth range {self.min_depth_m}..{self.max_depth_m} m is empty")
        if self.camera_mount and len(self.camera_mount) != 16:
            raise SlamError(f"slam.camera_mount needs 16 values (a 4x4 matrix), got "
                            f"{len(self.camera_mount)}")
        if self.motion_prior_acceleration_m_s2 < 0:
            raise SlamError(f"slam.motion_prior_acceleration_m_s2 must be >= 0, got "
                            f"{self.motion_prior_acceleration_m_s2}")
        if not (math.isfinite(self.depth_spread_share) and self.depth_spread_share >= 0):
            raise SlamError(f"slam.depth_spread_share must be >= 0, got {self.depth_spread_share}")
        if self.refine_iterations < 0:
            raise SlamError(f"slam.refine_iterations must be >= 0, got {self.refine_iterations}")
        if not 5 <= self.patch_size <= 63:
            raise SlamError(f"slam.patch_size must be 5 .. 63 px, got {self.patch_size}")
        if not 1 <= self.pyramid_levels <= 12:
            raise SlamError(f"slam.pyramid_levels must be 1 .. 12, got {self.pyramid_levels}")


@dataclass(frozen=True)
class Keyframe:
    index: int
    stamp_ns: int
    camera_pose: Matrix  # map_T_camera
    points: npt.NDArray[np.float64]  # (M, 3) map-frame points of its keypoints
    descriptors: npt.NDArray[np.uint8]  # (M, 32) ORB descriptors of those points

    @cached_property
    def packed(self) -> Packed:
        """The descriptors as the matcher's train side, packed once for every frame after."""
        return pack(self.descriptors)


@dataclass(frozen=True)
class TrackResult:
    stamp_ns: int
    status: TrackingStatus
    camera_pose: Matrix  # map_T_camera
    base_pose: Matrix  # map_T_base
    matches: int
    inliers: int
    keyframe: Keyframe | None  # the keyframe this frame became, if it did
    reference: Keyframe | None = None  # the keyframe most of the inliers came from
    prior: Prior = Prior.NONE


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
    # The motion model: the stamp of the last pose, and the velocity (rotation vector per second
    # and translation per second, in the body frame) of the last two fixes; None until known.
    stamp_ns: int | None = None
    velocity: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None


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
        self._camera_in_base = (
            np.array(self.config.camera_mount, dtype=np.float64).reshape(4, 4)
            if self.config.camera_mount
            else camera_in_base(self.config.camera_height_m, self.config.camera_pitch_rad))
        self._base_in_camera = invert(self._camera_in_base)
        self._orb: Any = None
        self._orb_area = 0
        self._state = _State()
        self._inverses: dict[int, Matrix] = {}  # camera_T_map of the keyframes, by index
        # The keyframes' camera centres in the map, row i the i-th of state.keyframes (rows past
        # their count are spare room, grown by doubling).
        self._centres = np.zeros((0, 3))
        compiled_kernel()  # compiled (or read from numba's cache) now, not on the first frame

    @property
    def keyframes(self) -> tuple[Keyframe, ...]:
        return tuple(self._state.keyframes)

    def track(self, stamp_ns: int, rgb: npt.NDArray[np.uint8], depth_mm: npt.NDArray[np.uint16],
              intrinsics: Intrinsics, odom: Matrix | None = None) -> TrackResult:
        """The pose of this frame; ``odom`` is the wheel odometry's odom_T_base at its stamp
        (None without wheel odometry: the motion model predicts)."""
        if rgb.shape[:2] != depth_mm.shape[:2]:
            raise SlamError(f"colour {rgb.shape[1]}x{rgb.shape[0]} and depth "
                            f"{depth_mm.shape[1]}x{depth_mm.shape[0]} are not registered")
        state = self._state
        keypoints, descriptors = self._features(rgb)
        predicted, prior = self._predict(odom, stamp_ns)
        pixels = self._corrected(keypoints, intrinsics)
        previous_odom, previous_pose, was_lost = state.odom, state.base_pose, state.lost
        previous_stamp = state.stamp_ns
        state.odom = odom
        state.stamp_ns = stamp_ns
        if state.base_pose is None:
            return self._finish(stamp_ns, TrackingStatus.INITIALISED, predicted, _NO_FIX,
                                keypoints, pixels, descriptors, depth_mm, intrinsics, prior,
                                force_keyframe=True)
        position_prior = None
        if (prior is Prior.MOTION_MODEL and self.config.motion_prior_acceleration_m_s2 > 0
                and previous_stamp is not None):
            elapsed = (stamp_ns - previous_stamp) / 1e9
            position_prior = (np.asarray(predicted @ self._camera_in_base),
                              self.config.motion_prior_acceleration_m_s2 * elapsed ** 2 / 2)
        fix = self._solve(keypoints, pixels, descriptors, predicted, prior, intrinsics, depth_mm,
                          position_prior)
        solved = fix.pose
        if solved is None:
            state.lost_frames += 1
            state.lost = True
            reanchor = state.lost_frames >= self.config.reanchor_after
            if reanchor:
                state.velocity = None  # extrapolating an old velocity further only adds error
            return self._finish(stamp_ns, TrackingStatus.LOST, predicted, fix, keypoints, pixels,
                                descriptors, depth_mm, intrinsics, prior, force_keyframe=reanchor)
        status = TrackingStatus.RECOVERED if state.lost else TrackingStatus.TRACKING
        state.lost, state.lost_frames = False, 0
        if (self.config.calibrate_odometry and not was_lost and odom is not None
                and fix.inliers >= self.config.calibration_min_inliers
                and previous_odom is not None and previous_pose is not None):
            state.calibration.observe(invert(previous_odom) @ odom, invert(previous_pose) @ solved,
                                      self.config)
        if self.config.fuse_odometry and odom is not None and self.config.ground_plane:
            solved = self._fuse(predicted, solved, fix.inliers)
        if (odom is None and self.config.motion_model and not was_lost
                and previous_pose is not None and previous_stamp is not None):
            state.velocity = _velocity(previous_pose, solved, stamp_ns - previous_stamp)
        return self._finish(stamp_ns, status, solved, fix, keypoints, pixels, descriptors,
                            depth_mm, intrinsics, prior, force_keyframe=False)

    # -- steps --------------------------------------------------------------------------------

    def _features(self, rgb: npt.NDArray[np.uint8]) -> tuple[tuple[cv2.KeyPoint, ...],
                                                               npt.NDArray[np.uint8] | None]:
        area = rgb.shape[0] * rgb.shape[1]
        if self._orb is None or area != self._orb_area:
            config = self.config
            features = round(config.features * max(1.0, area / (320 * 240)))
            self._orb = cv2.ORB.create(nfeatures=features, scaleFactor=1.2,
                                        nlevels=config.pyramid_levels,
                                        edgeThreshold=config.patch_size,
                                        patchSize=config.patch_size, fastThreshold=config.fast_threshold)
            self._orb_area = area
        gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) if rgb.ndim == 3 else rgb
        keypoints, descriptors = self._orb.detectAndCompute(gray, None)
        if descriptors is None:
            return tuple(keypoints), None
        return tuple(keypoints), np.asarray(descriptors, dtype=np.uint8)

    def _corrected(self, keypoints: tuple[cv2.KeyPoint, ...],
                   intrinsics: Intrinsics) -> npt.NDArray[np.float64] | None:
        """Where the keypoints would lie in the undistorted image; None when that is where they
        are (no distortion)."""
        if not keypoints or not intrinsics.distortion or not self.config.undistort:
            return None
        raw = _positions(keypoints)
        camera = np.asarray(intrinsics.matrix, dtype=np.float64)
        return np.asarray(cv2.undistortPoints(raw.reshape(-1, 1, 2), camera,
                                              np.array(intrinsics.distortion), P=camera),
                          dtype=np.float64).reshape(-1, 2)

    def _predict(self, odom: Matrix | None, stamp_ns: int) -> tuple[Matrix, Prior]:
        """map_T_base now: the last pose moved by the odometry's motion since the last frame,
        or without odometry by the motion model."""
        state = self._state
        if state.base_pose is None:
            return np.eye(4), Prior.NONE
        if odom is None:
            return self._extrapolate(stamp_ns)
        if state.odom is None:
            return state.base_pose, Prior.NONE
        step = invert(state.odom) @ odom
        config = self.config
        moved = float(np.hypot(step[0, 3], step[1, 3]))
        state.position_variance += (config.odometry_noise_m + config.odometry_noise_per_m * moved) ** 2
        state.heading_variance += (config.odometry_noise_rad
                                   + config.odometry_noise_per_rad * abs(yaw_of(step))) ** 2
        if self.config.calibrate_odometry:
            move, turn = state.calibration.scales(self.config)
            step = planar(float(step[0, 3]) * move, float(step[1, 3]) * move, yaw_of(step) * turn)
        return np.asarray(state.base_pose @ step), Prior.ODOMETRY

    def _extrapolate(self, stamp_ns: int) -> tuple[Matrix, Prior]:
        """The last pose moved on at the last fixes' velocity for the time since it."""
        state = self._state
        assert state.base_pose is not None
        if (not self.config.motion_model or state.velocity is None or state.stamp_ns is None
                or stamp_ns <= state.stamp_ns):
            return state.base_pose, Prior.NONE
        seconds = (stamp_ns - state.stamp_ns) / 1e9
        turn, move = state.velocity
        step = np.eye(4)
        step[:3, :3] = cv2.Rodrigues(turn * seconds)[0]
        step[:3, 3] = move * seconds
        predicted = np.asarray(state.base_pose @ step)
        if self.config.ground_plane:
            predicted = onto_ground_plane(predicted)
        return predicted, Prior.MOTION_MODEL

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

    def _solve(self, keypoints: tuple[cv2.KeyPoint, ...], pixels: npt.NDArray[np.float64] | None,
               descriptors: npt.NDArray[np.uint8] | None, predicted: Matrix, prior: Prior,
               intrinsics: Intrinsics, depth_mm: npt.NDArray[np.uint16],
               position_prior: tuple[Matrix, float] | None = None) -> _Fix:
        """The pose of the frame against the local map (pose None when lost);
        ``position_prior``: the predicted map_T_camera and how far (m) its position may be off,
        for the refinement."""
        config = self.config
        if descriptors is None or len(keypoints) < config.min_inliers:
            return _NO_FIX
        found = self._correspondences(keypoints, pixels, descriptors, predicted)
        if prior is not Prior.NONE:
            found = self._gate(found, predicted, intrinsics)
        object_points, image_points = found.object_points, found.image_points
        matches = len(object_points)
        if matches < config.min_inliers:
            return _Fix(matches, None, 0, None)
        camera = np.asarray(intrinsics.matrix, dtype=np.float64)
        error_px = config.reprojection_px * intrinsics.width / 320.0
        # Minimal P3P samples: the fewest points per hypothesis, so the most all-inlier draws.
        ok, rvec, tvec, inlier_index = cv2.solvePnPRansac(
            object_points, image_points, camera, None, iterationsCount=config.ransac_iterations,
            reprojectionError=error_px, confidence=0.999, flags=cv2.SOLVEPNP_AP3P)
        inliers = 0 if inlier_index is None else len(inlier_index)
        if not ok or inliers < config.min_inliers:
            return _Fix(matches, None, inliers, None)
        chosen = np.asarray(inlier_index, dtype=np.intp).reshape(-1)
        refined = cv2.solvePnPRefineLM(object_points[chosen], image_points[chosen], camera,
                                       None, rvec, tvec)
        camera_from_map = np.eye(4)
        camera_from_map[:3, :3] = np.asarray(cv2.Rodrigues(np.asarray(refined[0]))[0])
        camera_from_map[:3, 3] = np.asarray(refined[1]).reshape(3)
        if config.refine_iterations > 0:
            depth, usable, spread = self._keypoint_depths(
                _positions(keypoints)[found.query],
                depth_mm)
            octaves = np.fromiter((k.octave for k in keypoints), dtype=np.int64, count=len(keypoints))
            sigma = _OCTAVE_SIGMA[octaves[found.query] & 0xFF]
            camera_from_map, chosen = _refine(camera_from_map, object_points, image_points,
                                              np.where(usable, depth, np.nan), sigma, intrinsics,
                                              error_px, config, position_prior, spread)
            inliers = len(chosen)
            if inliers < config.min_inliers:
                return _Fix(matches, None, inliers, None)
        base = invert(camera_from_map) @ self._base_in_camera
        if config.ground_plane:
            base = onto_ground_plane(base)
        if prior is Prior.ODOMETRY:
            jump = invert(predicted) @ base
            if (float(np.linalg.norm(jump[:3, 3])) > config.max_jump_m
                    or rotation_angle(jump) > config.max_jump_rad):
                return _Fix(matches, None, inliers, None)
        sources = found.keyframes[chosen]
        values, counts = np.unique(sources, return_counts=True)
        reference = int(values[int(np.argmax(counts))])
        return _Fix(matches, np.asarray(base), inliers, reference)

    def _gate(self, found: _Matches, predicted: Matrix, intrinsics: Intrinsics) -> _Matches:
        """Matches whose map point projects near its keypoint from the predicted pose. Repeated
        textures (tiles, weaves) give many descriptor matches that are wrong; the prediction
        tells them apart. When too few pass (a poor prediction), all are kept."""
        object_points, image_points = found.object_points, found.image_points
        if len(object_points) == 0:
            return found
        camera_from_map = invert(predicted @ self._camera_in_base)
        optical = transform_points(camera_from_map, object_points)
        ahead = optical[:, 2] > 0.05
        depth = np.where(ahead, optical[:, 2], 1.0)
        u = intrinsics.fx * optical[:, 0] / depth + intrinsics.cx
        v = intrinsics.fy * optical[:, 1] / depth + intrinsics.cy
        gate = self.config.gate_px * intrinsics.width / 320.0
        near = ahead & (np.hypot(u - image_points[:, 0], v - image_points[:, 1]) < gate)
        if int(near.sum()) < self.config.min_inliers:
            return found
        return _Matches(object_points[near], image_points[near], found.query[near],
                        found.keyframes[near])

    def _local_map(self, predicted: Matrix) -> list[Keyframe]:
        """The latest keyframes and the older ones that saw this place from about this heading:
        matching against those bounds the drift when the robot comes back."""
        config = self.config
        keyframes = self._state.keyframes
        recent = keyframes[-config.local_map_keyframes:]
        if config.revisit_keyframes == 0:
            return list(recent)
        camera = predicted @ self._camera_in_base
        older = keyframes[:-config.local_map_keyframes]
        # The offset's translation is the distance between the camera centres (a rotation keeps
        # lengths): only keyframes whose centre is that near, with a margin for rounding, can
        # pass the exact test below, which then decides as it did over all of them.
        centres = self._centres[:len(older)]
        reach = config.revisit_distance_m * 1.01 + 1e-6
        close = np.flatnonzero(np.sum((centres - camera[:3, 3]) ** 2, axis=1) < reach * reach)
        nearby = []
        for keyframe in (older[i] for i in close):
            inverse = self._inverses.get(keyframe.index)
            if inverse is None:  # each older keyframe is looked at on every frame
                inverse = self._inverses[keyframe.index] = invert(keyframe.camera_pose)
            offset = inverse @ camera
            distance = float(np.linalg.norm(offset[:3, 3]))
            angle = rotation_angle(offset)
            if distance < config.revisit_distance_m and angle < config.revisit_angle_rad:
                nearby.append((distance + angle, keyframe.index, keyframe))
        nearby.sort(key=lambda item: (item[0], item[1]))
        return [k for _, _, k in nearby[:config.revisit_keyframes]] + list(recent)

    def _add_centre(self, row: int, centre: npt.NDArray[np.float64]) -> None:
        if row >= len(self._centres):
            grown = np.zeros((max(16, 2 * len(self._centres)), 3))
            grown[:len(self._centres)] = self._centres
            self._centres = grown
        self._centres[row] = centre

    def _correspondences(self, keypoints: tuple[cv2.KeyPoint, ...],
                         pixels: npt.NDArray[np.float64] | None,
                         descriptors: npt.NDArray[np.uint8], predicted: Matrix) -> _Matches:
        """Map points and pixels matched with the ratio test, keyframe by keyframe (one 3-D point
        seen by two keyframes would fail a ratio test over both); per keypoint the best match."""
        config = self.config
        count = len(descriptors)
        # Per keypoint, the best distance so far, and the map point and keyframe it came from.
        best = np.full(count, np.inf)
        points = np.zeros((count, 3))
        sources = np.zeros(count, dtype=np.intp)
        query = pack(descriptors)
        for keyframe in self._local_map(predicted):
            if len(keyframe.descriptors) < 2:
                continue
            # The two nearest train descriptors of each query, as BFMatcher.knnMatch(k=2) finds
            # them (equal distances keep the lower index first).
            two = nearest_two(query, keyframe.packed)
            first, second = two.first.astype(np.float64), two.second.astype(np.float64)
            passes = (first <= config.max_hamming) & (first < config.ratio_test * second)
            # Another keyframe's match replaces an earlier one only when strictly closer.
            better = passes & (first < best)
            best[better] = first[better]
            points[better] = keyframe.points[two.nearest[better]]
            sources[better] = keyframe.index
        order = np.flatnonzero(np.isfinite(best))
        if order.size == 0:
            return _Matches(np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(0, np.intp),
                            np.zeros(0, np.intp))
        image_points = _positions(keypoints)[order] if pixels is None else pixels[order]
        return _Matches(np.ascontiguousarray(points[order]), image_points,
                        order.astype(np.intp), sources[order])

    def _finish(self, stamp_ns: int, status: TrackingStatus, base_pose: Matrix, fix: _Fix,
                keypoints: tuple[cv2.KeyPoint, ...], pixels: npt.NDArray[np.float64] | None,
                descriptors: npt.NDArray[np.uint8] | None,
                depth_mm: npt.NDArray[np.uint16], intrinsics: Intrinsics, prior: Prior,
                force_keyframe: bool) -> TrackResult:
        state = self._state
        inliers = fix.inliers
        state.base_pose = base_pose
        camera_pose = np.asarray(base_pose @ self._camera_in_base)
        keyframe = None
        wanted = status is not TrackingStatus.LOST and self._wants_keyframe(camera_pose, inliers)
        if force_keyframe or wanted:
            keyframe = self._make_keyframe(stamp_ns, camera_pose, keypoints, pixels, descriptors,
                                           depth_mm, intrinsics)
            if keyframe is not None:
                state.keyframes.append(keyframe)
                self._add_centre(len(state.keyframes) - 1, keyframe.camera_pose[:3, 3])
                state.lost_frames = 0
                if self.config.revisit_keyframes == 0:  # nothing older is ever matched again
                    del state.keyframes[:-self.config.local_map_keyframes]
        reference = next((k for k in reversed(state.keyframes) if k.index == fix.reference),
                         None)
        return TrackResult(stamp_ns, status, camera_pose, base_pose, fix.matches, inliers, keyframe,
                           reference, prior)

    def _wants_keyframe(self, camera_pose: Matrix, inliers: int) -> bool:
        if not self._state.keyframes:
            return True
        config = self.config
        moved = invert(self._state.keyframes[-1].camera_pose) @ camera_pose
        return (float(np.linalg.norm(moved[:3, 3])) > config.keyframe_distance_m
                or rotation_angle(moved) > config.keyframe_angle_rad
                or inliers < config.keyframe_min_inliers)

    def _make_keyframe(self, stamp_ns: int, camera_pose: Matrix, keypoints: tuple[cv2.KeyPoint, ...],
                       corrected: npt.NDArray[np.float64] | None,
                       descriptors: npt.NDArray[np.uint8] | None, depth_mm: npt.NDArray[np.uint16],
                       intrinsics: Intrinsics) -> Keyframe | None:
        if descriptors is None or not keypoints:
            return None
        pixels = _positions(keypoints)
        depth, usable, _ = self._keypoint_depths(pixels, depth_mm)
        index = self._state.keyframes[-1].index + 1 if self._state.keyframes else 0
        if not np.any(usable):
            return None
        # Depth is read where the keypoint lies in the image; its ray is the undistorted one.
        rays = pixels if corrected is None else corrected
        optical = backproject(rays[usable, 0], rays[usable, 1], depth[usable], intrinsics)
        return Keyframe(index, stamp_ns, camera_pose, transform_points(camera_pose, optical),
                        np.ascontiguousarray(descriptors[usable]))

    def _keypoint_depths(self, pixels: npt.NDArray[np.float64], depth_mm: npt.NDArray[np.uint16]
                         ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_],
                                    npt.NDArray[np.float64]]:
        """Depth at each keypoint, usable where its 3x3 neighbourhood agrees (corners often sit on
        depth edges, where the reading belongs to either side), and that neighbourhood's spread
        (m, for the refinement's depth noise)."""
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
        return centre, usable, spread


@dataclass(frozen=True)
class _Matches:
    """Map points matched to keypoints: the keypoint's index and the keyframe's of each."""

    object_points: npt.NDArray[np.float64]  # (N, 3) in the map frame
    image_points: npt.NDArray[np.float64]  # (N, 2) pixels
    query: npt.NDArray[np.intp]
    keyframes: npt.NDArray[np.intp]


@dataclass(frozen=True)
class _Fix:
    matches: int
    pose: Matrix | None  # map_T_base; None when lost
    inliers: int
    reference: int | None


_NO_FIX = _Fix(0, None, 0, None)
_OCTAVE_SCALE = 1.2  # ORB's pyramid scale: a keypoint's position is good to this power of its level
# That power for each level a KeyPoint.octave's low byte can name, as Python's float power gives it.
_OCTAVE_SIGMA = np.array([_OCTAVE_SCALE ** level for level in range(256)], dtype=np.float64)
# Huber thresholds of the whitened residual (chi-square 95 % at 2 and 3 degrees of freedom).
_HUBER_PIXEL = math.sqrt(5.991)
_HUBER_PIXEL_DEPTH = math.sqrt(7.815)


def _positions(keypoints: tuple[cv2.KeyPoint, ...]) -> npt.NDArray[np.float64]:
    """(N, 2) keypoint positions: cv2's float32 coordinates, as each KeyPoint.pt gives them."""
    if not keypoints:
        return np.zeros((0, 2))
    return np.asarray(cv2.KeyPoint.convert(keypoints), dtype=np.float64).reshape(-1, 2)


def _velocity(before: Matrix, after: Matrix, elapsed_ns: int
              ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None:
    """(rotation vector per second, translation per second) in the body frame of ``before``."""
    if elapsed_ns <= 0:
        return None
    step = invert(before) @ after
    seconds = elapsed_ns / 1e9
    turn = np.asarray(cv2.Rodrigues(np.ascontiguousarray(step[:3, :3]))[0],
                      dtype=np.float64).reshape(3)
    return turn / seconds, np.asarray(step[:3, 3], dtype=np.float64) / seconds


def _refine(camera_from_map: Matrix, object_points: npt.NDArray[np.float64],
            image_points: npt.NDArray[np.float64], depth_m: npt.NDArray[np.float64],
            sigma_px: npt.NDArray[np.float64], intrinsics: Intrinsics, error_px: float,
            config: SlamConfig, position_prior: tuple[Matrix, float] | None = None,
            depth_spread_m: npt.NDArray[np.float64] | None = None
            ) -> tuple[Matrix, npt.NDArray[np.intp]]:
    """Gauss-Newton on SE(3) over the matches within ``error_px`` of the pose: reprojection
    (whitened by each keypoint's pyramid scale) and, where the frame measured depth at the
    keypoint, the depth (whitened by the sensor's noise at that depth); Huber weights; with
    ``position_prior`` (map_T_camera, m), the camera's position held to that pose's; with
    ``depth_spread_m`` (each keypoint's 3x3 depth spread) and ``depth_spread_share``, the depth's
    noise grown by that share of the spread. Twice:
    the matches are chosen again from the first result. Returns the pose and the inliers."""
    pose = camera_from_map
    has_depth = np.isfinite(depth_m)
    depth_sigma = config.depth_noise_per_m2 * np.where(has_depth, depth_m, 1.0) ** 2
    depth_sigma = np.maximum(depth_sigma, 1e-3)
    if config.depth_spread_share > 0 and depth_spread_m is not None:
        depth_sigma = np.hypot(depth_sigma, config.depth_spread_share * depth_spread_m)
    fx, fy = intrinsics.fx, intrinsics.fy
    chosen = np.zeros(0, dtype=np.intp)
    for _ in range(2):
        error = _reprojection_error(pose, object_points, image_points, intrinsics)
        chosen = np.flatnonzero(error < error_px)
        if len(chosen) < config.min_inliers:
            return pose, chosen
        points, pixels = object_points[chosen], image_points[chosen]
        sigma, measured, known = sigma_px[chosen], depth_m[chosen], has_depth[chosen]
        measured_sigma = depth_sigma[chosen]
        # What the iterations share: the depth residual's terms and the Huber thresholds.
        measured_or_zero = np.where(known, measured, 0.0)
        depth_scale = np.where(known, 1.0 / measured_sigma, 0.0)[:, None]
        threshold = np.where(known, _HUBER_PIXEL_DEPTH, _HUBER_PIXEL)
        n = len(points)
        for _ in range(config.refine_iterations):
            optical = transform_points(pose, points)
            x, y, z = optical[:, 0], optical[:, 1], np.maximum(optical[:, 2], 1e-3)
            # Each product once, in the order the expressions written out multiply it (-fx * x
            # is -(fx * x) to the bit: a negation rounds nothing).
            fx_x, fy_y, fy_x = fx * x, fy * y, fy * x
            squared = z * z
            ru = (fx_x / z + intrinsics.cx - pixels[:, 0]) / sigma
            rv = (fy_y / z + intrinsics.cy - pixels[:, 1]) / sigma
            rz = np.where(known, (z - measured_or_zero) / measured_sigma, 0.0)
            norm = np.sqrt(ru * ru + rv * rv + rz * rz)
            weight = np.where(norm <= threshold, 1.0, threshold / np.maximum(norm, 1e-12))
            # Jacobians of the residuals in a left perturbation (translation, rotation).
            ju = np.zeros((n, 6))
            jv = np.zeros((n, 6))
            jz = np.zeros((n, 6))
            ju[:, 0] = fx / z
            ju[:, 2] = -fx_x / squared
            ju[:, 3] = -fx_x * y / squared
            ju[:, 4] = fx * (1.0 + x * x / squared)
            ju[:, 5] = -fx * y / z
            jv[:, 1] = fy / z
            jv[:, 2] = -fy_y / squared
            jv[:, 3] = -fy * (1.0 + y * y / squared)
            jv[:, 4] = fy_x * y / squared
            jv[:, 5] = fy_x / z
            jz[:, 2] = 1.0
            jz[:, 3] = y
            jz[:, 4] = -x
            ju /= sigma[:, None]
            jv /= sigma[:, None]
            jz *= depth_scale
            w = weight[:, None]
            ju_w, jv_w, jz_w = ju * w, jv * w, jz * w
            hessian = ju_w.T @ ju + jv_w.T @ jv + jz_w.T @ jz
            gradient = ju_w.T @ ru + jv_w.T @ rv + jz_w.T @ rz
            if position_prior is not None:
                # The predicted camera's centre in this camera's frame: zero where they agree,
                # whatever the two orientations.
                offset = np.asarray(pose @ position_prior[0])[:3, 3]
                jp = np.zeros((3, 6))
                jp[:, :3] = np.eye(3)
                jp[:, 3:] = -_skew(offset)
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
    error = _reprojection_error(pose, object_points, image_points, intrinsics)
    return pose, np.flatnonzero(error < error_px)


def _skew(v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The matrix of the cross product with v."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _reprojection_error(camera_from_map: Matrix, object_points: npt.NDArray[np.float64],
                        image_points: npt.NDArray[np.float64],
                        intrinsics: Intrinsics) -> npt.NDArray[np.float64]:
    optical = transform_points(camera_from_map, object_points)
    ahead = optical[:, 2] > 0.05
    z = np.where(ahead, optical[:, 2], 1.0)
    u = intrinsics.fx * optical[:, 0] / z + intrinsics.cx
    v = intrinsics.fy * optical[:, 1] / z + intrinsics.cy
    error = np.hypot(u - image_points[:, 0], v - image_points[:, 1])
    return np.where(ahead, error, np.inf)
