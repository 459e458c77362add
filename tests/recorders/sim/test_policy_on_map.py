"""The policy on the SLAM pose and the map's grid, the default of new recordings: it reaches the
target, says so in frame map, and its log replays to the same bytes, all nodes or the policy
alone; ``policy_on_map=false`` is the odometry loop, and old configurations keep it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from objnav.episode import EpisodeConfig
from objnav.messages import Topic
from objnav.policy import Strategy
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import EpisodeResult, Outcome, run_episode
from replay.engine import replay_log
from replay.modes import Nodes
from replay.reader import LogReader
from replay.verify import verify
from tests.recorders.sim.scenes import KITCHENETTE, write

ON_MAP = EpisodeConfig(strategy=Strategy.SEMANTIC, target="cup", seed=2, max_time_s=25.0,
                       min_start_distance_m=1.5, camera=CameraConfig(width=128, height=96))


@pytest.fixture(scope="module")
def on_map(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, EpisodeResult]:
    folder = tmp_path_factory.mktemp("on-map")
    config = EpisodeConfig(**{**ON_MAP.__dict__, "scene": str(write(folder, KITCHENETTE))})
    log = folder / "semantic.mcap"
    with LogWriter(log) as writer:
        result = run_episode(config, writer)
    return log, result


def _frames(log: Path, topic: str) -> set[str]:
    with LogReader(log) as reader:
        return {str(m.message.header.frame_id) for m in reader.messages([topic])}


def test_the_policy_on_the_map_reaches_the_target(on_map: tuple[Path, EpisodeResult]) -> None:
    log, result = on_map
    assert result.outcome is Outcome.SUCCESS, result.summary_line()
    with LogReader(log) as reader:
        attached = reader.attachment("config.json")
        assert attached is not None
        counts = {t.topic: t.count for t in reader.topics()}
    assert json.loads(attached)["policy_on_map"] is True
    assert counts[Topic.MAP] > 0 and counts[Topic.SLAM_POSE] > 0
    # The plans and the goals are where the policy stepped: on the map.
    assert _frames(log, Topic.PLAN) == {"map"}
    assert _frames(log, Topic.DECISION) == {"map"}


@pytest.mark.parametrize("nodes", [Nodes.ALL, Nodes.POLICY])
def test_a_log_on_the_map_replays_identically(on_map: tuple[Path, EpisodeResult],
                                              nodes: Nodes) -> None:
    log, _ = on_map
    with LogReader(log) as reader:
        report = verify(reader, replay_log(reader, nodes=nodes), nodes)
    assert report.identical, report.first
    matched = {t.topic: t.matched for t in report.topics}
    assert matched[Topic.PLAN] > 0 and matched[Topic.DECISION] > 0 and matched[Topic.CMD_VEL] > 0


def test_the_odometry_loop_is_a_setting_and_old_logs_keep_it(tmp_path: Path) -> None:
    scene = write(tmp_path, KITCHENETTE)
    config = EpisodeConfig(**{**ON_MAP.__dict__, "scene": str(scene), "max_time_s": 3.0,
                              "policy_on_map": False})
    log = tmp_path / "odometry.mcap"
    with LogWriter(log) as writer:
        run_episode(config, writer)
    assert _frames(log, Topic.DECISION) == {"odom"}
    assert EpisodeConfig().policy_on_map
    old = json.loads(EpisodeConfig().to_json())
    del old["policy_on_map"]
    assert not EpisodeConfig.from_json(json.dumps(old)).policy_on_map
