"""/slam/status on the brain's outputs: every /slam/pose comes with its tracking state, and lost
frames are marked so (and kept out of the map unless the mapping asks for them)."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from objnav.brain import Brain, BrainConfig
from objnav.mapping import MappingConfig
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.perception.detector import CameraFrame
from objnav.policy import PolicyConfig, Strategy, make_policy
from objnav.policy.base import Action, Observation, Policy
from objnav.slam import SlamConfig
from objnav.slam.geometry import invert, matrix_from_pose, planar
from tests.objnav.slam.test_odometry import START, render

NS = 1_000_000_000


class NoDetector:
    needs_instances = False

    def detect(self, frame: CameraFrame) -> list[c.Detection]:
        return []


class Recording:
    """A random search that keeps what it was shown (to see the pose the brain hands it)."""

    def __init__(self) -> None:
        self.inner = make_policy(Strategy.RANDOM, PolicyConfig(target="cup"),
                                 np.random.default_rng(0))
        self.seen: list[Observation] = []

    @property
    def name(self) -> str:
        return "recording"

    def act(self, observation: Observation) -> Action:
        self.seen.append(observation)
        return self.inner.act(observation)


def run_brain(mapping: MappingConfig, policy: Policy | None = None,
              on_map: bool = False) -> list[tuple[str, Any, int]]:
    x, y, yaw = START
    poses = [(x + 0.04 * k, y, yaw) for k in range(6)]
    frames, intrinsics = render(poses)
    rng = np.random.default_rng(3)

    def noise() -> tuple[np.ndarray, np.ndarray]:  # corners everywhere, matching nothing
        return (rng.integers(0, 256, frames[0][0].shape, dtype=np.uint8),
                np.full_like(frames[0][1], 600))

    # Frames 2 and 3 see noise: lost, the second re-anchors a keyframe on the odometry.
    shown = [frames[0], frames[1], noise(), noise(), frames[4], frames[5]]
    policy = policy or make_policy(Strategy.RANDOM, PolicyConfig(target="cup"),
                                   np.random.default_rng(0))
    brain = Brain(NoDetector(), policy, BrainConfig(slam=SlamConfig(reanchor_after=2),
                                                    mapping=mapping, policy_on_map=on_map))
    outputs = brain.on_message(Topic.CAMERA_INFO, c.camera_info_to_msg(intrinsics, 0, "camera"), 0)
    for k, ((rgb, depth), pose) in enumerate(zip(shown, poses, strict=True)):
        t = (k + 1) * NS
        odom = c.Odometry(t, c.Pose.from_xy_yaw(*pose))
        for topic, message in ((Topic.COLOR_IMAGE, c.image_to_msg(rgb, "rgb8", t, "camera")),
                               (Topic.DEPTH_IMAGE, c.image_to_msg(depth, "16UC1", t, "camera")),
                               (Topic.ODOM, c.odometry_to_msg(odom))):
            outputs += brain.on_message(topic, message, t)
    return outputs


def test_every_pose_has_a_status_and_lost_frames_say_so() -> None:
    outputs = run_brain(MappingConfig())
    poses = [o for o in outputs if o[0] == Topic.SLAM_POSE]
    statuses = [c.slam_status_from_msg(o[1]) for o in outputs if o[0] == Topic.SLAM_STATUS]
    assert len(statuses) == len(poses) == 6
    # Each status right after its pose, at the same log time and stamp.
    for pose_at, status_at in zip((i for i, o in enumerate(outputs) if o[0] == Topic.SLAM_POSE),
                                  (i for i, o in enumerate(outputs) if o[0] == Topic.SLAM_STATUS),
                                  strict=True):
        assert status_at == pose_at + 1 and outputs[status_at][2] == outputs[pose_at][2]
    assert [s.stamp_ns for s in statuses] == [c.pose_stamped_from_msg(p[1]).stamp_ns for p in poses]
    S = c.SlamState
    assert [s.state for s in statuses] == [S.INITIALISING, S.TRACKED, S.LOST, S.LOST, S.RECOVERED,
                                           S.TRACKED]
    first, tracked, lost = statuses[0], statuses[1], statuses[2]
    assert first.new_keyframe and first.prior is c.SlamPrior.NONE
    assert tracked.prior is c.SlamPrior.ODOMETRY and tracked.inliers >= 40
    assert tracked.keyframe == 0 and tracked.keyframe_stamp_ns == 1 * NS
    assert lost.inliers == 0 and lost.keyframe == -1
    assert statuses[3].new_keyframe  # re-anchored on the odometry
    assert statuses[4].inliers >= 20 and statuses[4].keyframe >= 0


def test_lost_keyframes_are_mapped_only_when_asked() -> None:
    def mapped_stamps(mapping: MappingConfig) -> list[int]:
        return [c.grid_from_msg(o[1]).stamp_ns for o in run_brain(mapping) if o[0] == Topic.MAP]

    # The keyframe re-anchored at frame 4 (stamp 4 s) has the odometry's pose alone.
    assert 4 * NS not in mapped_stamps(MappingConfig())
    assert 4 * NS in mapped_stamps(MappingConfig(lost_keyframes=True))


def test_the_planar_odometry_prediction_is_unchanged_by_the_motion_model() -> None:
    # With wheel odometry the prediction is the odometry's, whatever the motion model says.
    x, y, yaw = START
    poses = [(x + 0.05 * k, y, yaw) for k in range(3)]
    frames, intrinsics = render(poses)
    from objnav.slam import Prior, RgbdOdometry

    odometry = RgbdOdometry(SlamConfig())
    priors = [odometry.track(k, *frame, intrinsics, planar(*pose)).prior
              for k, (frame, pose) in enumerate(zip(frames, poses, strict=True))]
    assert priors == [Prior.NONE, Prior.ODOMETRY, Prior.ODOMETRY]


def test_on_the_map_the_policy_steps_on_the_slam_pose_and_on_the_odometry_while_lost() -> None:
    recording = Recording()
    outputs = run_brain(MappingConfig(), recording, on_map=True)
    seen = recording.seen
    assert len(seen) == 6 and all(o.odom.frame_id == "map" for o in seen)
    slam = {p.stamp_ns: p.pose for p in (c.pose_stamped_from_msg(o[1]) for o in outputs
                                          if o[0] == Topic.SLAM_POSE)}
    states = [c.slam_status_from_msg(o[1]).state for o in outputs if o[0] == Topic.SLAM_STATUS]
    x, y, yaw = START
    odom = [matrix_from_pose(c.Pose.from_xy_yaw(x + 0.04 * k, y, yaw)) for k in range(6)]
    # Each step's pose is the one SLAM gave the frame before it, moved on by the odometry
    # since; the first step has no localisation yet.
    for k in range(1, 6):
        expected = matrix_from_pose(slam[k * NS]) @ invert(odom[k - 1]) @ odom[k]
        assert np.allclose(matrix_from_pose(seen[k].odom.pose), expected, atol=1e-9), k
    # Lost (frames 3 and 4, seen at steps 4 and 5): SLAM's pose is the odometry's prediction,
    # so the pose the policy gets moves on by the odometry's 0.04 m a step.
    assert states[2] is c.SlamState.LOST and states[3] is c.SlamState.LOST
    lost = [np.asarray(seen[k].odom.pose.position[:2]) for k in (2, 3, 4)]
    assert np.allclose([np.hypot(*(b - a)) for a, b in itertools.pairwise(lost)], 0.04,
                       atol=1e-6)
    # Off the map the same brain hands the policy the raw odometry.
    off = Recording()
    run_brain(MappingConfig(), off)
    assert all(o.odom.frame_id == "odom" for o in off.seen)
    assert [o.odom.pose for o in off.seen] != [o.odom.pose for o in seen]
