"""The TF tree of a sim log (REP 105): one tree from world, stamps equal to what it places,
every message in a frame of the tree, ground truth in the world."""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from objnav.episode import EpisodeConfig
from objnav.messages import Topic, spec_for
from objnav.messages import convert as c
from objnav.messages.frames import Frame
from objnav.messages.typestore import typestore
from objnav.policy import Strategy
from objnav.policy.base import SearchRevision
from objnav.slam.geometry import matrix_from_pose
from objnav.tf import Transform, tf_message_from_msg
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode
from replay.jsonify import to_jsonable
from replay.reader import LogReader
from replay.rounding import rounding_difference
from replay.verify import ADDED_OUTPUTS
from tests.recorders.bags.test_foxglove_layout import load_layout

# Search revision 4: from revision PROGRESS_AWARE on, the semantic node's start turn (4.7 s) comes before
# its first plan, and the first 4 s differ from the log recorded before the tree.
CONFIG = EpisodeConfig(seed=4, max_time_s=3.0, strategy=Strategy.SEMANTIC,
                       camera=CameraConfig(width=64, height=48),
                       search_revision=SearchRevision.VIEW_AWARE)


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tf") / "episode.mcap"
    with LogWriter(path) as writer:
        run_episode(CONFIG, writer)
    return path


def _by_topic(path: Path) -> dict[str, list[tuple[int, Any]]]:
    found: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    with LogReader(path) as reader:
        for message in reader.messages():
            found[message.topic].append((message.log_time_ns, message.message))
    return found


def _transforms(messages: list[tuple[int, Any]]) -> list[tuple[int, Transform]]:
    return [(t, transform) for t, m in messages for transform in tf_message_from_msg(m)]


def test_one_tree_reaches_every_frame_from_map(log: Path) -> None:
    topics = _by_topic(log)
    assert len(topics[Topic.TF_STATIC]) == 1
    parents: dict[str, set[str]] = defaultdict(set)
    for topic in (Topic.TF, Topic.TF_STATIC):
        for _, t in _transforms(topics[topic]):
            parents[t.child].add(t.parent)
    assert {child: sorted(p) for child, p in parents.items()} == {
        Frame.MAP: [Frame.WORLD], Frame.ODOM: [Frame.MAP], Frame.BASE_LINK: [Frame.ODOM],
        Frame.CAMERA_LINK: [Frame.BASE_LINK], Frame.CAMERA_OPTICAL: [Frame.CAMERA_LINK]}
    for frame in set(Frame) - {Frame.WORLD, Frame.MAP, Frame.BASE_LINK_GROUND_TRUTH}:
        chain = [frame.value]
        while chain[-1] in parents:
            (parent,) = parents[chain[-1]]
            chain.append(parent)
        assert Frame.MAP in chain and chain[-1] == Frame.WORLD, chain


def test_tf_stamps_equal_the_odometry_they_place(log: Path) -> None:
    topics = _by_topic(log)
    odometry = {t: m for t, m in topics[Topic.ODOM]}
    tf = topics[Topic.TF]
    assert [t for t, _ in tf] == sorted(odometry)  # one /tf per control step, at its log time
    for log_time, message in tf:
        to_odom, to_base = tf_message_from_msg(message)
        odom = c.odometry_from_msg(odometry[log_time])
        assert to_odom.stamp_ns == to_base.stamp_ns == odom.stamp_ns
        assert to_base.pose == odom.pose  # the odometry's own numbers, to the bit
    images = {c.time_from_msg(m.header.stamp) for _, m in topics[Topic.COLOR_IMAGE]}
    assert images <= {to.stamp_ns for _, to in _transforms(tf)}  # each image can be placed


def test_every_message_is_in_a_frame_of_the_tree(log: Path) -> None:
    topics = _by_topic(log)
    for topic in (Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE, Topic.CAMERA_INFO, Topic.INSTANCES,
                  Topic.DETECTIONS):
        assert {m.header.frame_id for _, m in topics[topic]} == {Frame.CAMERA_OPTICAL}, topic
    assert {m.header.frame_id for _, m in topics[Topic.CORPUS_FRAME]} <= {Frame.CAMERA_OPTICAL}
    for topic in (Topic.SLAM_POSE, Topic.MAP):
        assert {m.header.frame_id for _, m in topics[topic]} == {Frame.MAP}, topic
    assert topics[Topic.PLAN]
    assert {m.header.frame_id for _, m in topics[Topic.PLAN]} <= {Frame.MAP, Frame.ODOM}
    assert {m.header.frame_id for _, m in topics[Topic.GROUND_TRUTH_POSE]} == {Frame.WORLD}


def test_ground_truth_is_in_the_world_and_the_map_starts_at_the_start_pose(log: Path) -> None:
    topics = _by_topic(log)
    with LogReader(log) as reader:
        run = reader.run_metadata()
    assert run is not None
    x, y, yaw = (float(v) for v in run.extra["start"].split())
    (world_to_map, *_), = [tf_message_from_msg(m) for _, m in topics[Topic.TF_STATIC]]
    assert (world_to_map.parent, world_to_map.child) == (Frame.WORLD, Frame.MAP)
    truths = [c.pose_stamped_from_msg(m) for _, m in topics[Topic.GROUND_TRUTH_POSE]]
    np.testing.assert_allclose(world_to_map.pose.position, truths[0].pose.position, atol=1e-12)
    np.testing.assert_allclose(world_to_map.pose.position[:2], (x, y), atol=5e-4)
    assert abs(world_to_map.pose.yaw - yaw) < 5e-5
    # At the start the estimate (world -> map -> odom -> base_link) is the truth.
    to_odom, to_base = tf_message_from_msg(topics[Topic.TF][0][1])
    start = (matrix_from_pose(world_to_map.pose) @ matrix_from_pose(to_odom.pose)
             @ matrix_from_pose(to_base.pose))
    np.testing.assert_allclose(start, matrix_from_pose(truths[0].pose), atol=1e-9)
    # /ground_truth/tf is the same pose, as its own frame below the world.
    ground = _transforms(topics[Topic.GROUND_TRUTH_TF])
    assert [(t.parent, t.child, t.stamp_ns, t.pose) for _, t in ground] == [
        (Frame.WORLD, Frame.BASE_LINK_GROUND_TRUTH, p.stamp_ns, p.pose) for p in truths]


def test_annotations_accompany_every_detections_message(log: Path) -> None:
    topics = _by_topic(log)
    detections, drawn = topics[Topic.DETECTIONS], topics[Topic.DETECTION_ANNOTATIONS]
    assert [t for t, _ in drawn] == [t for t, _ in detections] and drawn
    for (_, found), (_, boxes) in zip(detections, drawn, strict=True):
        assert len(boxes.points) == len(found.detections) == len(boxes.texts)


def _layout_topics(node: Any) -> set[str]:
    """Every topic a layout's panel configuration names (keys and values that look like one)."""
    found: set[str] = set()
    if isinstance(node, dict):
        for key, value in node.items():
            if isinstance(key, str) and key.startswith("/"):
                found.add(key)
            found |= _layout_topics(value)
    elif isinstance(node, list):
        for value in node:
            found |= _layout_topics(value)
    elif isinstance(node, str) and node.startswith("/"):
        found.add(node.split(".")[0])
    return found


def test_the_foxglove_layout_finds_its_topics_and_frames_in_a_sim_log(log: Path) -> None:
    layout = load_layout()["configById"]
    with LogReader(log) as reader:
        types = {t.topic: t.msgtype for t in reader.topics()}
    named = _layout_topics(layout)
    assert named >= {"/detections/annotations", "/camera/color/camera_info", "/plan", "/map"}
    for topic in named:
        spec = spec_for(topic)
        assert spec is not None and types.get(topic) == spec.msgtype, topic
    topics = _by_topic(log)
    tree = {t.child for topic in (Topic.TF, Topic.TF_STATIC) for _, t in _transforms(topics[topic])}
    tree |= {t.parent for topic in (Topic.TF, Topic.TF_STATIC) for _, t in _transforms(topics[topic])}
    scene = layout["3D!scene"]
    assert scene["followTf"] in tree
    for topic in scene["topics"]:
        assert {m.header.frame_id for _, m in topics[topic]} <= tree, topic


def test_without_the_tree_an_episode_records_what_the_code_before_it_did(tmp_path: Path) -> None:
    before = Path(__file__).resolve().parents[2] / "data" / "sim-before-tf" / "semantic-4s.mcap"
    path = tmp_path / "old-way.mcap"
    with LogWriter(path) as writer:
        # That code's policy ran on the wheel odometry.
        run_episode(dataclasses.replace(CONFIG, max_time_s=4.0, publish_tf=False,
                                        annotate_detections=False, exact_map_redraw=False,
                                        map_band_volume=False,
                                        policy_on_map=False), writer)
    with LogReader(path) as now, LogReader(before) as then:
        # /slam/status (beside /slam/pose) and /clock came later than that log; everything else
        # is the same.
        recorded = [m for m in now.raw_messages()
                    if m.topic not in ADDED_OUTPUTS and m.topic != Topic.CLOCK]
        before_tf = list(then.raw_messages())
        assert [(m.topic, m.log_time_ns) for m in recorded] == [(m.topic, m.log_time_ns)
                                                                for m in before_tf]
        # Byte for byte, but for the last digits of the SLAM poses where this CPU's vector
        # kernels round differently from those of the machine that recorded the old log.
        store = typestore()
        for new, old in zip(recorded, before_tf, strict=True):
            if new.data != old.data:
                assert new.topic == Topic.SLAM_POSE
                assert rounding_difference(
                    to_jsonable(store.deserialize_cdr(old.data, old.msgtype), None),
                    to_jsonable(store.deserialize_cdr(new.data, new.msgtype), None)) is not None
