"""Replays and evaluation on the TF tree: new logs verify /tf and the annotations byte for byte,
logs from before the tree replay as they were, and eval trajectory reads poses from TF."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from objnav.cli.main import main
from objnav.episode import EpisodeConfig
from objnav.messages import Topic
from objnav.messages.typestore import typestore
from objnav.slam.geometry import invert, matrix_from_pose
from replay.engine import replay_log
from replay.modes import Nodes
from replay.poses import read_poses
from replay.reader import LogReader
from replay.verify import verify
from tests.replay.bags import write_bag

BEFORE_TF = Path(__file__).resolve().parents[1] / "data" / "sim-before-tf" / "semantic-4s.mcap"
NEW_OUTPUTS = {Topic.TF.value, Topic.DETECTION_ANNOTATIONS.value}


@pytest.mark.parametrize("nodes", [Nodes.ALL, Nodes.POLICY])
def test_a_log_from_before_the_tf_tree_replays_as_it_was(nodes: Nodes) -> None:
    with LogReader(BEFORE_TF) as reader:
        assert not NEW_OUTPUTS & {t.topic for t in reader.topics()}
        attached = reader.attachment("config.json")
        assert attached is not None
        config = EpisodeConfig.from_json(attached.decode())
        result = replay_log(reader, nodes=nodes)
        report = verify(reader, result, nodes)
    assert not (config.publish_tf or config.annotate_detections)
    # The old log was recorded on a CPU with other vector kernels: its SLAM poses may differ
    # here in their last digits, and in nothing else.
    assert report.equivalent, report.first
    assert {t.topic for t in report.rounded} <= {Topic.SLAM_POSE.value}
    assert not NEW_OUTPUTS & {o.topic for o in result.outputs}
    matched = {t.topic: t.matched for t in report.topics}
    assert matched[Topic.PLAN] > 0 and matched[Topic.CMD_VEL] > 0


@pytest.mark.parametrize("nodes", [Nodes.ALL, Nodes.POLICY])
def test_a_new_log_verifies_its_tf_and_annotations(short_sim_log: Path, nodes: Nodes) -> None:
    with LogReader(short_sim_log) as reader:
        counts = {t.topic: t.count for t in reader.topics()}
        result = replay_log(reader, nodes=nodes)
        report = verify(reader, result, nodes)
    assert report.identical, report.first
    matched = {t.topic: t.matched for t in report.topics}
    for topic in NEW_OUTPUTS:
        assert matched[topic] == counts[topic] > 0


def test_a_changed_tf_byte_is_a_divergence(short_sim_log: Path) -> None:
    with LogReader(short_sim_log) as reader:
        result = replay_log(reader)
        index = next(i for i, o in enumerate(result.outputs) if o.topic == Topic.TF)
        output = result.outputs[index]
        changed = bytearray(output.data)
        changed[-1] ^= 0x01
        result.outputs[index] = type(output)(output.topic, output.msgtype, output.log_time_ns,
                                             bytes(changed))
        report = verify(reader, result)
    assert not report.identical
    assert report.first is not None and report.first.topic == Topic.TF


def test_old_configurations_mean_no_tree() -> None:
    assert EpisodeConfig().publish_tf and EpisodeConfig().annotate_detections
    values = json.loads(EpisodeConfig().to_json())
    del values["publish_tf"], values["annotate_detections"]
    old = EpisodeConfig.from_json(json.dumps(values))
    assert not old.publish_tf and not old.annotate_detections


def _matrices(trajectory_positions: np.ndarray, quaternions: np.ndarray) -> list[np.ndarray]:
    from objnav.messages.convert import Pose

    return [matrix_from_pose(Pose(tuple(p), tuple(q)))  # type: ignore[arg-type]
            for p, q in zip(trajectory_positions, quaternions, strict=True)]


def test_tf_specs_give_the_estimate_and_the_truth(short_sim_log: Path) -> None:
    truth = read_poses(short_sim_log, Topic.GROUND_TRUTH_POSE.value)
    truth_tf = read_poses(short_sim_log, "/ground_truth/tf:world:base_link_ground_truth")
    np.testing.assert_array_equal(truth_tf.stamps, truth.stamps)
    np.testing.assert_array_equal(truth_tf.positions, truth.positions)
    in_world = read_poses(short_sim_log, "/tf:world:base_link")
    in_map = read_poses(short_sim_log, "/tf:map:base_link")
    odom = read_poses(short_sim_log, Topic.ODOM.value)
    np.testing.assert_array_equal(in_map.stamps, odom.stamps)
    np.testing.assert_allclose(in_world.positions[0], truth.positions[0], atol=1e-9)
    # world -> map is static: the same estimate, placed in the scene.
    world_t_map = _matrices(in_world.positions[:1], in_world.quaternions[:1])[0] @ invert(
        _matrices(in_map.positions[:1], in_map.quaternions[:1])[0])
    for w, m in zip(_matrices(in_world.positions, in_world.quaternions),
                    _matrices(in_map.positions, in_map.quaternions), strict=True):
        np.testing.assert_allclose(w, world_t_map @ m, atol=1e-9)
    # The truth in the map frame goes through the static world -> map of /tf_static.
    truth_in_map = read_poses(short_sim_log, "/ground_truth/tf:map:base_link_ground_truth")
    for t, m in zip(_matrices(truth.positions, truth.quaternions),
                    _matrices(truth_in_map.positions, truth_in_map.quaternions), strict=True):
        np.testing.assert_allclose(m, invert(world_t_map) @ t, atol=1e-9)


def test_eval_trajectory_on_tf(short_sim_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = str(short_sim_log)
    assert main(["eval", "trajectory", "--log", log, "--gt-topic",
                 "/ground_truth/tf:world:base_link_ground_truth", "--est-topic",
                 "/tf:world:base_link", "--align", "none", "--json"]) == 0
    in_world = json.loads(capsys.readouterr().out)
    assert main(["eval", "trajectory", "--log", log, "--gt-topic", "/tf:world:base_link",
                 "--est-topic", "/tf:map:base_link", "--json"]) == 0
    aligned = json.loads(capsys.readouterr().out)
    with LogReader(short_sim_log) as reader:
        ticks = next(t.count for t in reader.topics() if t.topic == Topic.ODOM)
    assert in_world["ate"]["pairs"] == ticks and 0.0 < in_world["ate"]["rmse"] < 0.2
    # The same estimate in two frames: after alignment nothing is left.
    assert aligned["ate"]["rmse"] < 1e-6


def test_an_imported_run_keeps_its_own_tf_and_its_replay_verifies(
        short_sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(short_sim_log, tmp_path / "bag", tf=True)
    run, out = tmp_path / "run.mcap", tmp_path / "replayed.mcap"
    assert main(["import", str(bag), "-o", str(run), "--target", "cup"]) == 0
    assert main(["replay", str(run), "-o", str(out)]) == 0
    with LogReader(short_sim_log) as source, LogReader(run) as imported, LogReader(out) as replayed:
        logged = [m.data for m in source.raw_messages([Topic.TF])]
        assert [m.data for m in imported.raw_messages([Topic.TF])] == logged
        assert [m.data for m in replayed.raw_messages([Topic.TF])] == logged
    capsys.readouterr()
    assert main(["replay", str(out), "--verify"]) == 0
    assert "identical" in capsys.readouterr().out


def test_export_rosbag2_carries_the_tree_and_the_annotations(
        short_sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rosbags.interfaces import QosDurability
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "bag"
    assert main(["export", "rosbag2", str(short_sim_log), str(bag)]) == 0
    capsys.readouterr()
    carried = (Topic.TF, Topic.TF_STATIC, Topic.GROUND_TRUTH_TF, Topic.DETECTION_ANNOTATIONS)
    with LogReader(short_sim_log) as log:
        expected = {t: [(m.log_time_ns, m.data) for m in log.raw_messages([t])] for t in carried}
    got: dict[str, list[tuple[int, bytes]]] = {t: [] for t in carried}
    with Reader(bag) as reader:
        connections = {c.topic: c for c in reader.connections}
        for connection, t, data in reader.messages([connections[t] for t in carried]):
            got[connection.topic].append((t, bytes(data)))
        latched = connections[Topic.TF_STATIC].ext.offered_qos_profiles[0]  # type: ignore[union-attr]
        moving = connections[Topic.TF].ext.offered_qos_profiles[0]  # type: ignore[union-attr]
    assert got == expected and all(expected.values())
    assert latched.durability is QosDurability.TRANSIENT_LOCAL
    assert moving.durability is QosDurability.VOLATILE


def test_floating_point_rounding_is_told_apart_from_a_divergence(short_sim_log: Path) -> None:
    with LogReader(short_sim_log) as reader:
        result = replay_log(reader)
        index = next(i for i, o in enumerate(result.outputs) if o.topic == Topic.SLAM_POSE)
        output = result.outputs[index]
        message = typestore().deserialize_cdr(output.data, output.msgtype)
        x = message.pose.position.x
        for nudge, equivalent in ((np.nextafter(x, np.inf), True), (x + 1e-3, False)):
            message.pose.position.x = float(nudge)
            data = typestore().serialize_cdr(message, output.msgtype)
            changed = list(result.outputs)
            changed[index] = type(output)(output.topic, output.msgtype, output.log_time_ns,
                                          bytes(data))
            report = verify(reader, dataclasses.replace(result, outputs=changed))
            assert not report.identical
            assert report.equivalent is equivalent
            poses = next(t for t in report.topics if t.topic == Topic.SLAM_POSE)
            assert (poses.rounded, poses.mismatched) == ((1, 0) if equivalent else (0, 1))
            if equivalent:
                assert report.first is None and 0 < poses.largest_rounding < 1e-15
            else:
                assert report.first is not None and report.first.fields == ("pose.position.x",)
