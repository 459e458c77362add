"""Replay from a log alone: byte-identical outputs, named divergences, what-if changes."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.cli.main import main
from objnav.episode import EpisodeConfig
from objnav.messages import Topic
from objnav.policy.base import SearchRevision
from objnav.world.camera import CameraConfig
from recorders.logwriter import Attachment, LogWriter
from recorders.sim.episode import run_episode
from replay.changes import Changes
from replay.engine import replay_log
from replay.errors import ReplayError
from replay.reader import LogReader
from replay.settings import apply_setting
from replay.verify import verify
from tests.replay.rewrite import without_topic


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("replay") / "episode.mcap"
    with LogWriter(path) as writer:
        run_episode(EpisodeConfig(seed=2, max_time_s=20.0,
                                  camera=CameraConfig(width=128, height=96)), writer)
    return path


def test_replay_matches_every_logged_output(sim_log: Path) -> None:
    with LogReader(sim_log) as reader:
        result = replay_log(reader)
        report = verify(reader, result)
    assert report.identical and report.first is None
    counts = {t.topic: t.matched for t in report.topics}
    assert counts[Topic.CMD_VEL] == 201 and counts[Topic.DETECTIONS] == 101
    assert counts[Topic.DECISION] >= 1
    # SLAM poses for every frame and maps on keyframes: replayed to the same bytes.
    assert counts[Topic.SLAM_POSE] == 101 and counts[Topic.MAP] >= 5


def test_replaying_twice_gives_identical_bytes(sim_log: Path) -> None:
    with LogReader(sim_log) as reader:
        first, second = replay_log(reader), replay_log(reader)
    assert first.outputs == second.outputs


def test_an_altered_output_byte_is_the_first_divergence(sim_log: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    with LogReader(sim_log) as reader:
        target = [m for m in reader.raw_messages([Topic.CMD_VEL])][50]
    # Rewrite the log with one byte of the 51st /cmd_vel changed (the last byte: angular.z).
    altered = tmp_path / "altered.mcap"
    with LogReader(sim_log) as reader, LogWriter(altered) as writer:
        for attachment in reader.attachments():
            writer.attach(Attachment(attachment.name, attachment.media_type,
                                     bytes(attachment.data)))
        for message in reader.raw_messages():
            data = message.data
            if message.topic == Topic.CMD_VEL and message.log_time_ns == target.log_time_ns:
                data = data[:-1] + bytes([data[-1] ^ 0x40])
            writer.write_serialized(message.topic, message.msgtype, data, message.log_time_ns)
    code = main(["replay", str(altered), "--verify"])
    out = capsys.readouterr().out
    assert code == 1
    assert "first divergence: mismatch on /cmd_vel #50" in out
    assert "angular.z" in out


def test_a_changed_setting_diverges(sim_log: Path, tmp_path: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "whatif.mcap"
    code = main(["replay", str(sim_log), "--set", "oracle.min_pixels=100000", "--verify",
                 "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 1 and "open loop" in text and "first divergence" in text
    with LogReader(out) as reader:
        topics = {t.topic for t in reader.topics()}
        assert reader.metadata()["objnav.replay"]["changes"] == '{"oracle.min_pixels": "100000"}'
        assert b'"min_pixels": 100000' in (reader.attachment("config.json") or b"")
    assert {Topic.COLOR_IMAGE, Topic.ODOM, Topic.DETECTIONS, Topic.CMD_VEL} <= topics
    # The replayed log replays to itself.
    assert main(["replay", str(out), "--verify"]) == 0


def test_settings_are_typed_and_checked() -> None:
    config = EpisodeConfig()
    assert apply_setting(config, "oracle.min_pixels", "80").oracle.min_pixels == 80
    assert apply_setting(config, "target", "mouse").target == "mouse"
    # A revision by its number, as config.json holds it (and as --set search_revision=1 reads).
    assert apply_setting(config, "search_revision", "1").search_revision is SearchRevision.SIDES_FIRST
    with pytest.raises(ReplayError, match="not one of 0, 1, 2"):
        apply_setting(config, "search_revision", "9")
    with pytest.raises(ReplayError, match=r"--set oracle\.bogus: unknown setting 'bogus'"):
        apply_setting(config, "oracle.bogus", "1")
    with pytest.raises(ReplayError, match="expected int"):
        apply_setting(config, "oracle.min_pixels", "many")
    # The configuration's own range checks become one-line errors, not tracebacks.
    with pytest.raises(ReplayError, match=r"--set seed=-1: the seed must be in 0\.\.4294967295"):
        apply_setting(config, "seed", "-1")
    with pytest.raises(ReplayError, match=r"--set camera\.width=100000: camera resolution"):
        apply_setting(config, "camera.width", "100000")


def test_missing_inputs_or_attachments(sim_log: Path, tmp_path: Path) -> None:
    bare = tmp_path / "bare.mcap"
    with LogReader(sim_log) as reader, LogWriter(bare) as writer:
        for message in reader.raw_messages([Topic.ODOM, Topic.CAMERA_INFO, Topic.COLOR_IMAGE,
                                            Topic.DEPTH_IMAGE]):
            writer.write_serialized(message.topic, message.msgtype, message.data,
                                    message.log_time_ns)
    with LogReader(bare) as reader, pytest.raises(ReplayError, match=r"no config\.json"):
        replay_log(reader)
    no_odom = tmp_path / "no-odom.mcap"
    with LogReader(sim_log) as reader, LogWriter(no_odom) as writer:
        for message in reader.raw_messages([Topic.CAMERA_INFO]):
            writer.write_serialized(message.topic, message.msgtype, message.data,
                                    message.log_time_ns)
    with LogReader(no_odom) as reader, pytest.raises(ReplayError, match="no /camera/color/image_raw"):
        replay_log(reader, Changes())


def test_diff_finds_the_first_changed_decision(sim_log: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    import json

    same = tmp_path / "same.mcap"
    assert main(["replay", str(sim_log), "-o", str(same)]) == 0
    capsys.readouterr()
    assert main(["diff", str(sim_log), str(same), "--json"]) == 0
    unchanged = json.loads(capsys.readouterr().out)
    assert unchanged["decisions"]["changed"] == 0 and unchanged["first_divergence_ns"] is None
    assert unchanged["open_loop"] is True
    other = tmp_path / "semantic.mcap"
    assert main(["replay", str(sim_log), "--strategy", "semantic", "--model", "default",
                 "-o", str(other)]) == 0
    capsys.readouterr()
    assert main(["diff", str(sim_log), str(other), "--json"]) == 0
    changed = json.loads(capsys.readouterr().out)
    assert changed["decisions"]["changed"] > 0 and changed["first_divergence_ns"] is not None
    assert main(["diff", str(sim_log), str(other)]) == 0
    text = capsys.readouterr().out
    assert "open-loop replay" in text and "first divergent decision at" in text


def test_batch_equals_one_by_one(sim_log: Path, tmp_path: Path) -> None:
    import polars as pl

    from replay.batch import verify_many, verify_one, write_table

    logs = [str(sim_log), str(tmp_path / "missing.mcap"), str(sim_log)]
    pooled = verify_many(logs, workers=2)
    assert pooled == [verify_one(p) for p in logs]
    assert [r.status for r in pooled] == ["identical", "error", "identical"]
    table = tmp_path / "batch.parquet"
    write_table(pooled, table)
    frame = pl.read_parquet(table)
    assert frame["status"].to_list() == ["identical", "error", "identical"]
    assert "no such file" in frame["error"][1]


def test_resim_without_change_reproduces_the_log(sim_log: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "resim.mcap"
    assert main(["resim", str(sim_log), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "original" in text and "resimulated" in text
    with LogReader(sim_log) as a, LogReader(out) as b:
        assert [(m.topic, m.log_time_ns, m.data) for m in a.raw_messages()] == [
            (m.topic, m.log_time_ns, m.data) for m in b.raw_messages()]
        assert b.metadata()["objnav.episode"] == a.metadata()["objnav.episode"]
    changed = tmp_path / "resim-bed.mcap"
    assert main(["resim", str(sim_log), "--set", "target=bed", "-o", str(changed)]) == 0
    with LogReader(changed) as reader:
        assert reader.run_metadata() is not None and reader.run_metadata().target == "bed"


def test_policy_only_replay_on_logged_detections(sim_log: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from replay.modes import Nodes

    with LogReader(sim_log) as reader:
        result = replay_log(reader, nodes=Nodes.POLICY)
        report = verify(reader, result, Nodes.POLICY)
    assert report.identical
    assert {t.topic for t in report.topics} >= {Topic.CMD_VEL, Topic.DECISION}
    assert Topic.DETECTIONS not in {t.topic for t in report.topics}
    out = tmp_path / "policy.mcap"
    assert main(["replay", str(sim_log), "--nodes", "policy", "-o", str(out)]) == 0
    assert main(["replay", str(out), "--nodes", "policy", "--verify"]) == 0


def test_slam_status_comes_with_every_pose_and_old_logs_verify_without_it(
        sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from objnav.messages import convert as c
    from objnav.messages import deserialize
    from replay.modes import Nodes

    with LogReader(sim_log) as reader:
        statuses = [c.slam_status_from_msg(m.message) for m in reader.messages([Topic.SLAM_STATUS])]
        poses = [c.pose_stamped_from_msg(m.message) for m in reader.messages([Topic.SLAM_POSE])]
    assert [s.stamp_ns for s in statuses] == [p.stamp_ns for p in poses]
    assert statuses[0].state is c.SlamState.INITIALISING
    assert {s.prior for s in statuses[1:]} == {c.SlamPrior.ODOMETRY}
    old = without_topic(sim_log, tmp_path / "before-status.mcap", Topic.SLAM_STATUS)
    with LogReader(old) as reader:
        result = replay_log(reader)
        report = verify(reader, result)
    assert report.identical and report.not_compared == (Topic.SLAM_STATUS,)
    assert Topic.SLAM_STATUS not in {t.topic for t in report.topics}
    replayed = [c.slam_status_from_msg(deserialize(o.data, o.msgtype))
                for o in result.outputs if o.topic == Topic.SLAM_STATUS]
    assert replayed == statuses
    assert main(["replay", str(old), "--verify"]) == 0
    out = capsys.readouterr().out
    assert "not compared: /slam/status" in out and "identical" in out
    assert f"SLAM: {len(statuses)} frames, " in out
    # A log that has /slam/status verifies it like every output; a policy-only replay reads it.
    with LogReader(sim_log) as reader:
        report = verify(reader, replay_log(reader))
        policy = verify(reader, replay_log(reader, nodes=Nodes.POLICY), Nodes.POLICY)
    assert {t.topic: t.matched for t in report.topics}[Topic.SLAM_STATUS] == len(statuses)
    assert policy.identical


def test_slam_settings_on_a_sim_log(sim_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with LogReader(sim_log) as reader:
        result = replay_log(reader, Changes(settings=(("slam.max_depth_m", "3.0"),
                                                      ("mapping.lost_keyframes", "false"))))
        report = verify(reader, result)
    assert not report.identical  # the SLAM saw less depth
    assert result.brain is not None and result.brain.config.slam is not None
    assert result.brain.config.slam.max_depth_m == 3.0
    assert main(["replay", str(sim_log), "--set", "slam.bogus=1"]) == 1
    assert "unknown setting 'bogus'" in capsys.readouterr().err


def test_info_says_how_many_frames_were_lost(sim_log: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from objnav.messages import convert as c

    with LogReader(sim_log) as reader:
        states = [c.slam_status_from_msg(m.message).state
                  for m in reader.messages([Topic.SLAM_STATUS])]
    lost = states.count(c.SlamState.LOST)
    assert main(["info", str(sim_log)]) == 0
    assert f"SLAM:         {len(states)} frames, {lost} lost" in capsys.readouterr().out
    assert main(["info", str(sim_log), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["slam"]["lost"] == lost
