from __future__ import annotations

import math

import numpy as np

from objnav.brain import Brain, BrainConfig, front_clearance
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.perception import OracleDetector
from objnav.policy import PolicyConfig, Strategy, make_policy

K = c.Intrinsics.from_horizontal_fov(64, 48, math.pi / 3)


def test_front_clearance_sees_a_wall_and_ignores_the_floor() -> None:
    level = BrainConfig(camera_height_m=0.45, camera_pitch_rad=0.0)
    wall = np.full((48, 64), 1500, dtype=np.uint16)
    assert front_clearance(wall, K, level) == 1.5
    # Floor only: depth of the floor plane below a level camera 0.45 m high.
    rows = np.arange(48)[:, None] - K.cy
    floor = np.where(rows > 0, 0.45 * K.fy / np.maximum(rows, 1e-9) * 1000, 0) * np.ones((1, 64))
    assert front_clearance(np.clip(floor, 0, 65535).astype(np.uint16), K, level) == math.inf


def test_brain_outputs_detections_then_commands() -> None:
    policy = make_policy(Strategy.RANDOM, PolicyConfig(target="cup"), np.random.default_rng(0))
    brain = Brain(OracleDetector({1: "cup"}), policy)
    t = 5_000_000_000
    instances = np.zeros((48, 64), np.uint16)
    instances[20:30, 28:36] = 1
    inputs = [
        (Topic.CAMERA_INFO, c.camera_info_to_msg(K, t, "camera")),
        (Topic.COLOR_IMAGE, c.image_to_msg(np.zeros((48, 64, 3), np.uint8), "rgb8", t, "camera")),
        (Topic.DEPTH_IMAGE, c.image_to_msg(np.full((48, 64), 2000, np.uint16), "16UC1", t, "camera")),
        (Topic.INSTANCES, c.image_to_msg(instances, "16UC1", t, "camera")),
        (Topic.ODOM, c.odometry_to_msg(c.Odometry(t, c.Pose()))),
    ]
    outputs = [out for topic, msg in inputs for out in brain.on_message(topic, msg, t)]
    topics = [topic for topic, _, _ in outputs]
    assert topics == [Topic.DETECTIONS, Topic.DECISION, Topic.CMD_VEL]
    (detection,) = c.detections_from_msg(outputs[0][1])
    assert detection.class_name == "cup"
    decision = c.decision_from_msg(outputs[1][1])
    assert decision.mode is c.DecisionMode.APPROACH_TARGET and decision.chosen_class == "cup"
    velocity = c.twist_from_msg(outputs[2][1])
    assert velocity.linear > 0  # the cup is straight ahead, 2 m away
