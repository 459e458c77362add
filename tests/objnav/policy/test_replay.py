"""Every new strategy replays from its log alone to the same bytes (the oracle's knowledge too)."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.episode import EpisodeConfig
from objnav.messages import Topic
from objnav.policy import Strategy
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode
from replay.engine import replay_log
from replay.reader import LogReader
from replay.verify import verify
from tests.recorders.sim.scenes import KITCHENETTE, write


@pytest.mark.parametrize("strategy", [Strategy.TRAVERSAL, Strategy.SEMANTIC_FRONTIER,
                                      Strategy.ORACLE])
def test_a_short_episode_replays_identically(strategy: Strategy, tmp_path: Path) -> None:
    scene = write(tmp_path, KITCHENETTE)
    log = tmp_path / f"{strategy.value}.mcap"
    with LogWriter(log) as writer:
        run_episode(EpisodeConfig(scene=str(scene), strategy=strategy, target="cup", seed=1,
                                  max_time_s=6.0, min_start_distance_m=1.5,
                                  camera=CameraConfig(width=128, height=96)), writer)
    with LogReader(log) as reader:
        report = verify(reader, replay_log(reader))
    assert report.identical, report.first
    counts = {t.topic: t.matched for t in report.topics}
    assert counts[Topic.CMD_VEL] > 10 and counts[Topic.DECISION] >= 1
