"""The TF tree at one moment: the latest transform of each edge, composed between any two frames
of one tree."""

from __future__ import annotations

import math

import numpy as np

from objnav.messages import convert as c
from objnav.tf import Transform, tf_message_to_msg
from replay.frame_tree import FrameTree


def tree(*transforms: Transform) -> FrameTree:
    frames = FrameTree()
    frames.add_message(tf_message_to_msg(list(transforms)))
    return frames


def test_frames_compose_up_to_the_common_parent_and_back_down() -> None:
    frames = tree(Transform("world", "map", 0, c.Pose.from_xy_yaw(2.0, 1.0, math.pi / 2)),
                  Transform("map", "odom", 0, c.Pose.from_xy_yaw(1.0, 0.0, 0.0)),
                  Transform("/odom", "base_link", 0, c.Pose.from_xy_yaw(0.5, 0.0, 0.0)),
                  Transform("world", "truth", 0, c.Pose.from_xy_yaw(2.0, 3.0, 0.0)))
    assert frames.frames() == ["base_link", "map", "odom", "truth", "world"]
    base = frames.lookup("map", "base_link")
    assert base is not None and np.allclose(base[:3, 3], [1.5, 0.0, 0.0])
    # world -> truth is (2, 3); in the map, turned a quarter and moved by (2, 1): (2, 0).
    truth = frames.lookup("map", "truth")
    assert truth is not None and np.allclose(truth[:3, 3], [2.0, 0.0, 0.0])
    back = frames.lookup("truth", "map")
    assert back is not None and np.allclose(back @ truth, np.eye(4))
    same = frames.lookup("odom", "/odom")
    assert same is not None and np.array_equal(same, np.eye(4))


def test_a_later_transform_replaces_the_earlier_one_and_separate_trees_do_not_join() -> None:
    frames = tree(Transform("map", "odom", 0, c.Pose.from_xy_yaw(1.0, 0.0, 0.0)),
                  Transform("camera", "lens", 0, c.Pose()))
    frames.add_message(tf_message_to_msg([Transform("map", "odom", 1, c.Pose.from_xy_yaw(
        3.0, 0.0, 0.0))]))
    odom = frames.lookup("map", "odom")
    assert odom is not None and np.allclose(odom[:3, 3], [3.0, 0.0, 0.0])
    assert frames.lookup("map", "lens") is None
    assert frames.lookup("map", "nowhere") is None


def test_a_loop_ends_the_walk_instead_of_hanging() -> None:
    frames = tree(Transform("a", "b", 0, c.Pose()), Transform("b", "a", 0, c.Pose()),
                  Transform("b", "c", 0, c.Pose()))
    # A loop has no root: its frames are placed nowhere, and the lookup returns.
    assert frames.lookup("a", "c") is None
    assert frames.lookup("c", "a") is None
