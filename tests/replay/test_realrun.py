"""Replay of imported real runs: bags written with rosbags from a sim run's sensors, imported with
objnav import, replayed on the real-run brain (no oracle, no scene, no config.json)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin

from objnav.cli.main import main
from objnav.messages import Topic, deserialize, serialize
from objnav.messages import convert as c
from objnav.policy import Strategy
from objnav.slam import LATEST_SLAM, SlamConfig, SlamRevision
from objnav.slam.geometry import camera_in_base
from replay.changes import Changes
from replay.engine import Snapshots, replay_log
from replay.errors import ReplayError
from replay.reader import LogMessage, LogReader
from replay.realrun import (
    REALRUN_ATTACHMENT,
    DetectionSource,
    MountSource,
    RealRunConfig,
    SlamProfile,
    mount_from_tf,
    node_configs,
    still_odometry,
)
from tests.objnav.perception import models
from tests.replay.bags import HEIGHT_M, NS, PITCH_RAD, write_bag
from tests.replay.rewrite import rewritten


def imported(sim_log: Path, folder: Path, name: str, **bag_options: object) -> Path:
    bag = write_bag(sim_log, folder / f"{name}-bag", **bag_options)  # type: ignore[arg-type]
    run = folder / f"{name}.mcap"
    assert main(["import", str(bag), "-o", str(run), "--target", "cup"]) == 0
    return run


@pytest.fixture(scope="module")
def real_run(short_sim_log: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return imported(short_sim_log, tmp_path_factory.mktemp("real"), "run")


def raw(path: Path, topic: str) -> list[tuple[int, bytes]]:
    with LogReader(path) as reader:
        return [(m.log_time_ns, m.data) for m in reader.raw_messages([topic])]


def test_the_real_run_brain_reproduces_the_sim_brains_slam_and_map(
        real_run: Path, short_sim_log: Path, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    with LogReader(real_run) as reader:
        assert reader.attachment("config.json") is None
    out = tmp_path / "replayed.mcap"
    # Same mount, ground plane and SLAM settings as the simulator's brain, logged detections for
    # the oracle's.
    assert main(["replay", str(real_run), "--ground-plane", "--camera-height", str(HEIGHT_M),
                 "--camera-pitch", str(PITCH_RAD), "--set", "slam_profile=sim",
                 # The simulator's new recordings draw the grid without stray blocks, from the
                 # band volume; a real run's replay does so when asked.
                 "--set", "mapping.exact_redraw=true", "--set", "mapping.band_volume=true",
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "real run: semantic search for 'cup', detections logged" in text
    assert "ground plane on" in text
    for topic in (Topic.SLAM_POSE, Topic.MAP, Topic.DETECTIONS):
        assert raw(out, topic) == raw(short_sim_log, topic), topic
    with LogReader(out) as reader:
        config = RealRunConfig.from_json((reader.attachment(REALRUN_ATTACHMENT) or b"").decode(),
                                         "test")
        assert reader.attachment("semantic_model.json") is not None
        assert reader.metadata()["objnav.replay"]["brain"] == "real run"
    assert config.mount is MountSource.FLAGS and config.detections is DetectionSource.LOGGED
    assert config.strategy is Strategy.SEMANTIC and config.target == "cup" and config.odometry


def test_a_replayed_real_run_verifies_and_evaluates(real_run: Path, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "replayed.mcap"
    assert main(["replay", str(real_run), "-o", str(out)]) == 0
    capsys.readouterr()
    # A replayed log of an imported run rebuilds the same brain from its realrun.json.
    assert main(["replay", str(out), "--verify"]) == 0
    text = capsys.readouterr().out
    assert "identical: every output matches" in text and "(tf)" in text
    assert main(["eval", "trajectory", "--log", str(out), "--gt-topic", "/ground_truth/pose",
                 "--est-topic", "/slam/pose", "--json"]) == 0
    evaluation = json.loads(capsys.readouterr().out)
    assert evaluation["ate"]["pairs"] >= 35
    # The default is the real-run brain: no ground plane, yet the sim camera's motion is tracked.
    assert 0.0 < evaluation["ate"]["rmse"] < 0.3


def test_the_mount_comes_from_tf(real_run: Path, short_sim_log: Path, tmp_path: Path) -> None:
    with LogReader(real_run) as reader:
        mount = mount_from_tf(reader)
    assert mount is not None and mount.source is MountSource.TF and mount.note == ""
    assert mount.height_m == pytest.approx(HEIGHT_M, abs=1e-9)
    assert mount.pitch_rad == pytest.approx(PITCH_RAD, abs=1e-9)
    bare = imported(short_sim_log, tmp_path, "no-tf", mount=False)
    with LogReader(bare) as reader:
        assert mount_from_tf(reader) is None
        result = replay_log(reader)
    assert isinstance(result.config, RealRunConfig)
    assert result.config.mount is MountSource.IDENTITY and result.config.camera_height_m == 0.0


def test_depth_stamped_apart_is_paired_and_odometry_may_be_missing(
        short_sim_log: Path, tmp_path: Path) -> None:
    frames = len(raw(short_sim_log, Topic.COLOR_IMAGE))
    late = imported(short_sim_log, tmp_path, "late-depth", depth_offset_ns=7_000_000)
    folder = tmp_path / "snapshots"
    folder.mkdir()
    with LogReader(late) as reader:
        result = replay_log(reader, snapshots=Snapshots(folder, every_s=3.0))
        # A snapshot keeps the pairing state too (a colour image waiting for its depth).
        start = reader.index.start_ns + 4 * NS
        resumed = replay_log(reader, start_ns=start, snapshots=Snapshots(folder))
    assert resumed.resumed_from is not None
    assert resumed.outputs == [o for o in result.outputs if o.log_time_ns >= start]
    poses = [o for o in result.outputs if o.topic == Topic.SLAM_POSE]
    detections = [o for o in result.outputs if o.topic == Topic.DETECTIONS]
    # Every frame paired (the last one's odometry never comes, so it is not localised).
    assert len(detections) == frames and len(poses) == frames - 1
    handheld = imported(short_sim_log, tmp_path, "handheld", odometry=False)
    with LogReader(handheld) as reader:
        result = replay_log(reader)
    assert isinstance(result.config, RealRunConfig) and not result.config.odometry
    assert len([o for o in result.outputs if o.topic == Topic.SLAM_POSE]) == frames


def test_a_learned_detector_on_the_images(real_run: Path, tmp_path: Path) -> None:
    weights = models.save(models.CentredYolo(), tmp_path / "centred.pt")
    out = tmp_path / "detected.mcap"
    assert main(["replay", str(real_run), "--weights", str(weights), "-o", str(out)]) == 0
    with LogReader(out) as reader:
        config = RealRunConfig.from_json((reader.attachment(REALRUN_ATTACHMENT) or b"").decode(),
                                         "test")
        classes = {d.class_name for m in reader.messages([Topic.DETECTIONS])
                   for d in c.detections_from_msg(m.message)}
    assert config.detections is DetectionSource.TORCHSCRIPT and len(config.weights_sha256) == 64
    assert classes == {"cup", "chair"}  # CentredYolo's two classes
    assert main(["replay", str(out), "--verify"]) == 0
    other = models.save(models.Weak(), tmp_path / "centred.pt")  # the same file, new weights
    assert other == weights
    with LogReader(out) as reader, pytest.raises(ReplayError, match="not the weights this log"):
        replay_log(reader)


def test_clear_errors_for_imported_runs(real_run: Path, short_sim_log: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(real_run), "--verify"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "an imported run" in err and "-o OUT" in err
    bare = imported(short_sim_log, tmp_path, "no-detections", detections=False)
    with LogReader(bare) as reader, pytest.raises(ReplayError, match="no /detections to take"):
        replay_log(reader, Changes(detections=DetectionSource.LOGGED))
    assert main(["replay", str(short_sim_log), "--camera-height", "0.5"]) == 1
    assert "apply to imported real runs" in capsys.readouterr().err
    assert main(["replay", str(real_run), "--detector", "maskrcnn"]) == 1
    assert "needs --weights" in capsys.readouterr().err


def test_no_target_is_a_clear_error(short_sim_log: Path, tmp_path: Path) -> None:
    bag = write_bag(short_sim_log, tmp_path / "bag", storage=StoragePlugin.SQLITE3)
    run = tmp_path / "untargeted.mcap"
    assert main(["import", str(bag), "-o", str(run)]) == 0
    with LogReader(run) as reader, pytest.raises(ReplayError, match="give --target CLASS"):
        replay_log(reader)
    with LogReader(run) as reader:
        result = replay_log(reader, Changes(target="bed", strategy=Strategy.RANDOM))
    assert isinstance(result.config, RealRunConfig) and result.config.target == "bed"


def test_real_run_config_round_trip() -> None:
    config = RealRunConfig(target="tv", strategy=Strategy.RANDOM, detections=DetectionSource.MASKRCNN,
                           weights="/w.pt", weights_sha256="ab" * 32, camera_height_m=0.3,
                           camera_pitch_rad=math.radians(10), mount=MountSource.TF,
                           ground_plane=True, odometry=False)
    assert RealRunConfig.from_json(config.to_json(), "test") == config
    with pytest.raises(ReplayError, match=r"test: not a real-run configuration: .*unknown fields"):
        RealRunConfig.from_json('{"target": "tv", "bogus": 1}', "test")
    with pytest.raises(ReplayError, match="needs a navigation target"):
        RealRunConfig(target="")


def test_slam_and_mapping_settings_on_an_imported_run(real_run: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "set.mcap"
    assert main(["replay", str(real_run), "--set", "slam.max_depth_m=8", "--set",
                 "mapping.max_range_m=2.5", "--set", "slam.features=300", "-o", str(out)]) == 0
    assert "SLAM: 41 frames, " in capsys.readouterr().out
    with LogReader(out) as reader:
        config = RealRunConfig.from_json((reader.attachment(REALRUN_ATTACHMENT) or b"").decode(),
                                         "test")
        result = replay_log(reader)
    assert config.node_settings == (("slam.max_depth_m", "8"), ("mapping.max_range_m", "2.5"),
                                    ("slam.features", "300"))
    assert config.slam_profile is SlamProfile.REAL_SENSOR
    slam, mapping = node_configs(config)
    assert slam.max_depth_m == 8.0 and slam.features == 300 and not slam.ground_plane
    assert mapping is not None and mapping.max_range_m == 2.5
    # The replayed log rebuilds the same brain from its realrun.json: identical outputs.
    assert main(["replay", str(out), "--verify"]) == 0
    capsys.readouterr()
    with LogReader(real_run) as reader:
        default = replay_log(reader)
    poses = [o.data for o in result.outputs if o.topic == Topic.SLAM_POSE]
    assert poses != [o.data for o in default.outputs if o.topic == Topic.SLAM_POSE]
    # An unknown key names the known ones; a bad value names the setting.
    assert main(["replay", str(real_run), "--set", "slam.max_depth=8"]) == 1
    err = capsys.readouterr().err
    assert "unknown setting 'max_depth'" in err and "max_depth_m" in err and "reprojection_px" in err
    assert main(["replay", str(real_run), "--set", "mapping.max_range_m=0.1"]) == 1
    assert "max_range_m must exceed" in capsys.readouterr().err
    assert main(["replay", str(real_run), "--set", "bogus=1"]) == 1
    assert "slam.…" in capsys.readouterr().err


def test_a_handheld_run_tracks_on_its_motion_model_with_the_tf_mount(
        short_sim_log: Path, tmp_path: Path) -> None:
    handheld = imported(short_sim_log, tmp_path, "handheld", odometry=False)
    with LogReader(handheld) as reader:
        mount = mount_from_tf(reader)  # no /odom: the base is the top of the tree above the camera
        result = replay_log(reader)
    assert mount is not None and mount.source is MountSource.TF
    matrix = np.array(mount.matrix).reshape(4, 4)
    assert np.allclose(matrix, camera_in_base(HEIGHT_M, PITCH_RAD), atol=1e-9)
    assert isinstance(result.config, RealRunConfig) and not result.config.odometry
    assert result.config.mount_matrix == mount.matrix
    statuses = [c.slam_status_from_msg(deserialize(o.data, o.msgtype))
                for o in result.outputs if o.topic == Topic.SLAM_STATUS]
    assert len(statuses) == len(raw(short_sim_log, Topic.COLOR_IMAGE))
    # No odometry: from the third frame the motion model predicts (until tracking is lost long
    # enough to re-anchor; then it starts again from two fixes).
    assert statuses[1].prior is c.SlamPrior.NONE and statuses[2].prior is c.SlamPrior.MOTION_MODEL
    for k, status in enumerate(statuses[2:], start=2):
        assert (status.prior is c.SlamPrior.MOTION_MODEL
                or any(s.state is c.SlamState.LOST for s in statuses[k - 3:k])), k
    # 128x96 frames 0.2 s apart are far from a real camera's 30 Hz; most still track.
    tracked = sum(s.state is not c.SlamState.LOST for s in statuses)
    assert tracked > len(statuses) / 2


def test_a_still_odometry_counts_as_none(short_sim_log: Path, tmp_path: Path) -> None:
    run = imported(short_sim_log, tmp_path, "still")

    def still(message: LogMessage) -> bytes:
        if message.topic != Topic.ODOM:
            return bytes(message.data)
        odom = c.odometry_from_msg(deserialize(message.data, message.msgtype))
        return serialize(c.odometry_to_msg(c.Odometry(
            odom.stamp_ns, c.Pose(), frame_id=odom.frame_id, child_frame_id=odom.child_frame_id)))

    still_log = rewritten(run, tmp_path / "still-odom.mcap", still)
    with LogReader(still_log) as reader:
        assert still_odometry(reader)
        config = replay_log(reader).config
    with LogReader(run) as reader:
        assert not still_odometry(reader)
    assert isinstance(config, RealRunConfig) and not config.odometry


def test_a_replayed_run_without_a_profile_rebuilds_the_sim_settings() -> None:
    old = RealRunConfig(target="cup", ground_plane=True, camera_height_m=HEIGHT_M,
                        camera_pitch_rad=PITCH_RAD)
    values = json.loads(old.to_json())
    for name in ("slam_profile", "node_settings", "mount_matrix", "slam_revision"):
        del values[name]  # as realrun.json was written before these existed
    config = RealRunConfig.from_json(json.dumps(values), "old")
    assert config.slam_profile is SlamProfile.SIM
    assert config.slam_revision is SlamRevision.ORIGINAL and old.slam_revision is LATEST_SLAM
    slam, mapping = node_configs(config)
    assert slam == SlamConfig(ground_plane=True, camera_height_m=HEIGHT_M,
                              camera_pitch_rad=PITCH_RAD, undistort=False)
    assert mapping is not None and mapping.lost_keyframes


# The first 2 s of the real TUM freiburg1_rpy (a hand-held Kinect), shipped with the tests.
TUM_RPY = Path(__file__).resolve().parents[1] / "data" / "tum-fr1_rpy-2s"


def test_a_tum_folder_imports_replays_and_its_slam_pose_scores_against_its_ground_truth(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The README's two commands on a real hand-held camera: with no odometry and no TF the
    camera is its own base, so /slam/pose is the camera's pose, as the ground truth is."""
    from objnav.evaluation.metrics import evaluate_trajectories
    from replay.poses import read_poses

    log, out = tmp_path / "rpy.mcap", tmp_path / "replayed.mcap"
    assert main(["import", str(TUM_RPY), "-o", str(log), "--camera", "tum-fr1"]) == 0
    assert main(["replay", str(log), "-o", str(out), "--detector", "none",
                 "--target", "chair"]) == 0
    assert "hand-held camera" in capsys.readouterr().out
    evaluation = evaluate_trajectories(read_poses(out, "/ground_truth/pose"),
                                       read_poses(out, "/slam/pose"), max_diff_s=0.02)
    second = evaluation.rpe_per_second
    assert second is not None and len(evaluation.ate.matches) == 60
    assert second.rotation_deg.rmse <= 2.0 and second.translation_m.rmse <= 0.05
    assert evaluation.ate.translation_m.rmse <= 0.030
    assert main(["replay", str(out), "--verify"]) == 0  # the replayed log replays to its bytes


def test_a_real_run_configured_before_the_search_revisions_searches_as_it_did() -> None:
    from objnav.policy.base import DEFAULT_SEARCH, SearchRevision

    config = RealRunConfig(target="cup")
    assert config.search_revision is DEFAULT_SEARCH
    assert RealRunConfig.from_json(config.to_json(), "realrun.json") == config
    old = json.loads(config.to_json())
    del old["search_revision"]
    parsed = RealRunConfig.from_json(json.dumps(old), "realrun.json")
    assert parsed.search_revision is SearchRevision.ORIGINAL
