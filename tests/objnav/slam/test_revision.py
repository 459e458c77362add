"""The simulated robot's SLAM revisions: new recordings get the latest, old logs the original."""

from __future__ import annotations

import json
import math

import numpy as np

from objnav.episode import EpisodeConfig, episode_brain
from objnav.slam import LATEST_SLAM, RgbdOdometry, SlamConfig, SlamRevision
from objnav.slam.geometry import Matrix, invert, planar, yaw_of
from tests.objnav.slam.test_odometry import render


def test_new_recordings_run_the_latest_slam_and_old_logs_the_original() -> None:
    assert EpisodeConfig().slam_revision is LATEST_SLAM is SlamRevision.DEPTH_SPREAD
    values = json.loads(EpisodeConfig().to_json())
    assert values["slam_revision"] == int(LATEST_SLAM)
    del values["slam_revision"]
    old = EpisodeConfig.from_json(json.dumps(values))
    assert old.slam_revision is SlamRevision.ORIGINAL
    camera = EpisodeConfig().camera
    mount = dict(camera_height_m=camera.height_m, camera_pitch_rad=camera.pitch_rad)
    assert episode_brain(old, {1: "cup"}).config.slam == SlamConfig(**mount)
    latest = episode_brain(EpisodeConfig(), {1: "cup"}).config.slam
    assert latest == SlamConfig.simulated(LATEST_SLAM, **mount) != SlamConfig(**mount)
    assert latest is not None and latest.refine_iterations > 0
    assert SlamConfig.simulated(SlamRevision.ORIGINAL) == SlamConfig()


def _track(config: SlamConfig, poses: list[tuple[float, float, float]],
           frames: list[tuple[np.ndarray, np.ndarray]], intrinsics: object
           ) -> list[tuple[Matrix, Matrix]]:
    """(truth, estimate) per frame, map_T_base from the first pose, on wheel odometry that
    reads 3 % too far and 6 % too much turn (three times the sim's scale errors)."""
    odometry = RgbdOdometry(config)
    first = planar(*poses[0])
    out = []
    for k, ((rgb, depth), pose) in enumerate(zip(frames, poses, strict=True)):
        truth = invert(first) @ planar(*pose)
        wheels = planar(truth[0, 3] * 1.03, truth[1, 3] * 1.03, yaw_of(truth) * 1.06)
        result = odometry.track(k, rgb, depth, intrinsics, wheels)  # type: ignore[arg-type]
        out.append((truth, result.base_pose))
    return out


def test_the_latest_slam_holds_the_pose_through_a_turn_in_place_and_a_drive() -> None:
    # A turn in place at full speed (15 degrees a frame, as the robot turns at 5 Hz) to 150
    # degrees, then 0.75 m straight on.
    x, y, yaw = 2.0, 11.2, 0.2
    poses = [(x, y, yaw + math.radians(15) * k) for k in range(11)]
    yaw = poses[-1][2]
    poses += [(x + 0.05 * k * math.cos(yaw), y + 0.05 * k * math.sin(yaw), yaw)
              for k in range(1, 16)]
    frames, intrinsics = render(poses)
    errors = {}
    for revision in SlamRevision:
        track = _track(SlamConfig.simulated(revision), poses, frames, intrinsics)
        offsets = [invert(truth) @ estimate for truth, estimate in track]
        position = math.sqrt(float(np.mean([o[0, 3] ** 2 + o[1, 3] ** 2 for o in offsets])))
        heading = max(abs(yaw_of(o)) for o in offsets)
        errors[revision] = (position, heading)
    # Measured: revision 0 2.2 cm and 1.6 degrees, revision 1 1.0 cm and 0.23 degrees.
    position, heading = errors[LATEST_SLAM]
    assert position < 0.015 and heading < math.radians(0.5)
    old_position, old_heading = errors[SlamRevision.ORIGINAL]
    assert position < 0.7 * old_position and heading < old_heading - math.radians(1.0)
