"""Closed-loop episodes: determinism, every topic at its rate, success and failure causes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from objnav.episode import EpisodeConfig, Localisation, episode_brain
from objnav.messages import Topic
from objnav.world.camera import CameraConfig
from objnav.world.errors import EpisodeError
from recorders.logwriter import LogWriter
from recorders.sim.episode import FailureCause, Outcome, run_episode
from replay.reader import LogReader
from tests.recorders.sim.scenes import ONE_ROOM, write

SMALL_CAMERA = CameraConfig(width=96, height=72)


def record(path: Path, config: EpisodeConfig) -> None:
    with LogWriter(path) as writer:
        run_episode(config, writer)


def test_the_same_episode_twice_gives_identical_messages(tmp_path: Path) -> None:
    config = EpisodeConfig(seed=3, max_time_s=6.0, camera=SMALL_CAMERA)
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    record(a, config)
    record(b, config)
    with LogReader(a) as ra, LogReader(b) as rb:
        first = [(m.topic, m.log_time_ns, m.data) for m in ra.raw_messages()]
        second = [(m.topic, m.log_time_ns, m.data) for m in rb.raw_messages()]
    assert first == second and len(first) > 100
    assert a.read_bytes() == b.read_bytes()


def test_the_same_episode_gives_the_same_bytes_on_a_busy_machine(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    config = EpisodeConfig(seed=3, max_time_s=4.0, camera=SMALL_CAMERA)
    calm, busy = tmp_path / "calm.mcap", tmp_path / "busy.mcap"
    record(calm, config)
    now = [0.0]

    def slow() -> float:  # every look at the clock is two seconds after the last
        now[0] += 2.0
        return now[0]

    monkeypatch.setattr("recorders.logwriter.writer.time.monotonic", slow)
    record(busy, config)
    # With a wall-clock flush every message would close a chunk here.
    assert calm.read_bytes() == busy.read_bytes()


def test_a_recorded_episode_has_every_topic_at_its_rate(tmp_path: Path) -> None:
    path = tmp_path / "e.mcap"
    record(path, EpisodeConfig(seed=1, max_time_s=10.0, camera=SMALL_CAMERA))
    with LogReader(path) as reader:
        counts = {t.topic: t.count for t in reader.topics()}
        run = reader.run_metadata()
        scene_text = reader.attachment("scene.toml")
        config_text = reader.attachment("config.json")
    for topic in (Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE, Topic.CAMERA_INFO, Topic.INSTANCES,
                  Topic.DETECTIONS):
        assert counts[topic] == 51, topic  # 5 Hz over 10 s, both ends included
    for topic in (Topic.ODOM, Topic.GROUND_TRUTH_POSE, Topic.CMD_VEL):
        assert counts[topic] == 101, topic  # 10 Hz
    assert counts[Topic.SLAM_POSE] == 51  # a pose per frame
    assert 1 <= counts[Topic.MAP] <= 51  # a map per keyframe
    assert counts[Topic.DECISION] >= 1
    assert run is not None and run.target == "cup" and run.strategy == "random" and run.seed == 1
    assert scene_text is not None and b'name = "apartment"' in scene_text
    assert config_text is not None and b'"max_time_s": 10.0' in config_text


def test_success_when_the_target_is_reached_in_view(tmp_path: Path) -> None:
    scene = write(tmp_path, ONE_ROOM)
    result = run_episode(EpisodeConfig(scene=str(scene), seed=0, max_time_s=120.0,
                                       min_start_distance_m=1.5, camera=SMALL_CAMERA))
    assert result.outcome is Outcome.SUCCESS, result.summary_line()
    assert result.target_seen and result.cause is FailureCause.NONE
    end = result.end
    assert ((end.x - 3.0) ** 2 + (end.y - 2.0) ** 2) ** 0.5 <= 1.0 + 0.4 + 0.01
    assert result.path_length_m > 0
    assert result.summary_line().startswith("success in ")


def test_timeout_names_its_cause() -> None:
    result = run_episode(EpisodeConfig(target="teddy bear", seed=2, max_time_s=4.0,
                                       camera=SMALL_CAMERA))
    assert result.outcome is Outcome.TIMEOUT
    assert result.cause in (FailureCause.NEVER_SAW_TARGET, FailureCause.STUCK)
    assert "timeout after 4.0 s" in result.summary_line()


def test_bad_configuration_is_a_sim_error(tmp_path: Path) -> None:
    with pytest.raises(EpisodeError, match="no 'giraffe' in the scene"):
        run_episode(EpisodeConfig(target="giraffe", max_time_s=1.0, camera=SMALL_CAMERA))
    with pytest.raises(EpisodeError, match="multiple of the camera rate"):
        EpisodeConfig(control_rate_hz=10.0, camera_rate_hz=3.0)
    with pytest.raises(EpisodeError, match="mapping needs localisation slam"):
        EpisodeConfig(localisation=Localisation.ODOMETRY, mapping=True)


def test_configurations_round_trip_and_old_logs_ran_on_odometry() -> None:
    config = EpisodeConfig(seed=4, localisation=Localisation.ODOMETRY, mapping=False)
    assert EpisodeConfig.from_json(config.to_json()) == config
    assert EpisodeConfig.from_json(EpisodeConfig().to_json()) == EpisodeConfig()
    old = json.loads(EpisodeConfig().to_json())
    del old["localisation"], old["mapping"]
    parsed = EpisodeConfig.from_json(json.dumps(old))
    assert parsed.localisation is Localisation.ODOMETRY and not parsed.mapping


def test_new_recordings_search_by_the_latest_revision_old_logs_by_the_first() -> None:
    from objnav.policy.base import DEFAULT_SEARCH, SearchRevision

    assert EpisodeConfig().search_revision is DEFAULT_SEARCH
    assert json.loads(EpisodeConfig().to_json())["search_revision"] == int(DEFAULT_SEARCH)
    old = json.loads(EpisodeConfig().to_json())
    del old["search_revision"]
    assert EpisodeConfig.from_json(json.dumps(old)).search_revision is SearchRevision.ORIGINAL
    brain = episode_brain(EpisodeConfig.from_json(json.dumps(old)), None)
    assert brain.policy.config.search_revision is SearchRevision.ORIGINAL  # type: ignore[attr-defined]
