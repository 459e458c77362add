"""Visual odometry on rendered frames with a known motion, on a real TUM pair, through a blank
wall and back, and to the bit on a second run."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from objnav.messages.convert import Intrinsics
from objnav.paths import datasets_dir
from objnav.slam import RgbdOdometry, SlamConfig, SlamError, TrackingStatus
from objnav.slam.geometry import invert, planar, rotation_angle, yaw_of
from objnav.world.camera import CameraConfig
from objnav.world.scene import load_scene
from recorders.sim.world import SimWorld

# Poses in the apartment's kitchen looking at the counter (x, y, yaw), and a move from there.
START = (2.0, 11.2, 0.2)
MOVES = [(0.15, 0.0, 0.0), (0.10, 0.05, 0.15), (0.0, 0.0, -0.3)]


def render(poses: list[tuple[float, float, float]]) -> tuple[list[tuple[np.ndarray, np.ndarray]], Intrinsics]:
    camera = CameraConfig()
    with SimWorld(load_scene(datasets_dir() / "scenes" / "apartment.toml"), camera,
                  np.random.default_rng(0)) as world:
        frames = [world.render(*pose) for pose in poses]
    return [(f.rgb, f.depth_mm) for f in frames], camera.intrinsics


def relative(a: tuple[float, float, float], b: tuple[float, float, float]) -> np.ndarray:
    return np.asarray(invert(planar(*a)) @ planar(*b))


@pytest.mark.parametrize("move", MOVES)
def test_a_known_motion_is_recovered_from_rendered_frames(move: tuple[float, float, float]) -> None:
    x, y, yaw = START
    dx, dy, dyaw = move
    end = (x + dx * math.cos(yaw) - dy * math.sin(yaw), y + dx * math.sin(yaw) + dy * math.cos(yaw),
           yaw + dyaw)
    (first, second), intrinsics = render([START, end])
    truth = relative(START, end)
    # The wheel odometry is 20 % and 3 degrees off; the images must correct it.
    wrong = planar(truth[0, 3] * 1.2, truth[1, 3] * 1.2, yaw_of(truth) + math.radians(3))
    # The visual fix alone (no fusion with the odometry's prediction).
    odometry = RgbdOdometry(SlamConfig(fuse_odometry=False))
    assert odometry.track(0, *first, intrinsics, np.eye(4)).status is TrackingStatus.INITIALISED
    result = odometry.track(1, *second, intrinsics, wrong)
    assert result.status is TrackingStatus.TRACKING and result.inliers >= 40
    error = invert(truth) @ result.base_pose
    assert np.linalg.norm(error[:3, 3]) < 0.02
    assert rotation_angle(error) < math.radians(0.7)
    # Fused, the estimate moves from the prediction toward the fix by the Kalman gain: part way.
    fused = RgbdOdometry(SlamConfig())
    fused.track(0, *first, intrinsics, np.eye(4))
    blended = fused.track(1, *second, intrinsics, wrong).base_pose
    prediction_error = abs(yaw_of(invert(truth) @ wrong))
    blended_error = abs(yaw_of(invert(truth) @ blended))
    assert 0.0 < blended_error < prediction_error - math.radians(0.5)


def tum_frame(name: str) -> tuple[np.ndarray, np.ndarray]:
    folder = datasets_dir() / "tum-fr1_desk-pair"
    rgb = cv2.cvtColor(cv2.imread(str(folder / f"{name}.png")), cv2.COLOR_BGR2RGB)
    raw = cv2.imread(str(folder / f"{name}_depth.png"), cv2.IMREAD_UNCHANGED)
    depth_mm = np.round(raw.astype(np.float64) / 5.0).astype(np.uint16)  # 5000 per metre
    return rgb, depth_mm


def test_the_real_tum_pair_gives_a_small_motion_with_many_inliers() -> None:
    intrinsics = Intrinsics(640, 480, 520.9, 521.0, 325.1, 249.7)
    # A hand-held camera: no floor to keep to, no wheel odometry.
    odometry = RgbdOdometry(SlamConfig(ground_plane=False, max_jump_m=1.0, max_jump_rad=1.0))
    odometry.track(0, *tum_frame("1"), intrinsics)
    result = odometry.track(1, *tum_frame("2"), intrinsics)
    assert result.status is TrackingStatus.TRACKING
    assert result.inliers >= 100 and result.inliers / result.matches > 0.6
    motion = invert(odometry.keyframes[0].camera_pose) @ result.camera_pose
    assert 0.02 < np.linalg.norm(motion[:3, 3]) < 0.3
    assert rotation_angle(motion) < math.radians(10)


def test_a_blank_wall_falls_back_to_odometry_and_tracking_recovers() -> None:
    poses = [START, (START[0] + 0.05, START[1], START[2]), (START[0] + 0.1, START[1], START[2])]
    frames, intrinsics = render(poses)
    blank = (np.full_like(frames[0][0], 200), np.full_like(frames[0][1], 600))
    odometry = RgbdOdometry(SlamConfig())
    odometry.track(0, *frames[0], intrinsics, planar(*poses[0]))
    before = odometry.track(1, *frames[1], intrinsics, planar(*poses[1]))
    assert before.status is TrackingStatus.TRACKING
    lost = odometry.track(2, *blank, intrinsics, planar(*poses[2]))
    assert lost.status is TrackingStatus.LOST
    # While lost, the pose follows the odometry's motion exactly.
    assert np.allclose(lost.base_pose, before.base_pose @ relative(poses[1], poses[2]), atol=1e-12)
    tracked = odometry.track(3, *frames[2], intrinsics, planar(*poses[2]))
    assert tracked.status is TrackingStatus.RECOVERED and tracked.inliers >= 40
    assert np.linalg.norm(tracked.base_pose[:3, 3] - lost.base_pose[:3, 3]) < 0.03


def test_the_same_frames_give_the_same_poses_to_the_bit() -> None:
    x, y, yaw = START
    poses = [(x + 0.05 * k, y, yaw + 0.03 * k) for k in range(5)]
    frames, intrinsics = render(poses)

    def run() -> list[bytes]:
        odometry = RgbdOdometry(SlamConfig())
        return [odometry.track(k, *frame, intrinsics, planar(*pose)).camera_pose.tobytes()
                for k, (frame, pose) in enumerate(zip(frames, poses, strict=True))]

    assert run() == run()


def test_bad_input_is_a_slam_error(tmp_path: Path) -> None:
    with pytest.raises(SlamError, match="min_inliers"):
        SlamConfig(min_inliers=3)
    intrinsics = Intrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
    with pytest.raises(SlamError, match="not registered"):
        RgbdOdometry().track(0, np.zeros((24, 32, 3), np.uint8), np.zeros((12, 16), np.uint16),
                             intrinsics)


def test_the_odometry_calibration_learns_the_wheels_scale() -> None:
    from objnav.slam.odometry import _OdometryCalibration

    config = SlamConfig()
    calibration = _OdometryCalibration()
    assert calibration.scales(config) == (1.0, 1.0)  # no evidence yet
    for k in range(40):
        turn, move = 0.3 * (-1) ** k, 0.05
        # The wheels report 10 % more turn and 5 % less distance than the camera sees.
        calibration.observe(planar(move * 0.95, 0.0, turn * 1.1), planar(move, 0.0, turn), config)
    distance, heading = calibration.scales(config)
    assert heading == pytest.approx(1 / 1.1) and distance == pytest.approx(1 / 0.95)
    for _ in range(20):
        calibration.observe(planar(0.0, 0.0, 0.5), planar(0.0, 0.0, 1.5), config)
    assert calibration.scales(config)[1] == config.calibration_bounds[1]  # bounded


def test_the_keypoint_scales_are_the_powers_of_the_octave_written_out() -> None:
    from objnav.slam.odometry import _OCTAVE_SCALE, _OCTAVE_SIGMA

    # What the refinement's whitening read per keypoint before the table: a float power of
    # the octave's low byte; the table must give it to the bit.
    octaves = np.array([0, 1, 2, 3, 7, 255, 256 + 3, -1], dtype=np.int64)
    expected = [_OCTAVE_SCALE ** max(0, int(o) & 0xFF) for o in octaves]
    assert _OCTAVE_SIGMA[octaves & 0xFF].tolist() == expected
