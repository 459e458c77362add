"""Search revision 3 (GIVEN_UP_KEPT) in a whole episode: the kitchenette's cup is still reached,
by the decision node and by semantic-frontier, on the SLAM map (the default of new recordings)."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.episode import EpisodeConfig
from objnav.policy import Strategy
from objnav.policy.base import SearchRevision
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import Outcome, run_episode
from replay.engine import replay_log
from replay.reader import LogReader
from replay.verify import verify
from tests.recorders.sim.scenes import KITCHENETTE, write


@pytest.mark.parametrize("strategy", [Strategy.SEMANTIC, Strategy.SEMANTIC_FRONTIER])
def test_revision_3_reaches_the_kitchenette_cup_and_replays(tmp_path: Path,
                                                           strategy: Strategy) -> None:
    scene = write(tmp_path, KITCHENETTE)
    log = tmp_path / "episode.mcap"
    with LogWriter(log) as writer:
        result = run_episode(EpisodeConfig(
            scene=str(scene), strategy=strategy, target="cup", seed=2, max_time_s=30.0,
            min_start_distance_m=1.5, camera=CameraConfig(width=128, height=96),
            search_revision=SearchRevision.GIVEN_UP_KEPT), writer)
    assert result.outcome is Outcome.SUCCESS, result.summary_line()
    with LogReader(log) as reader:
        report = verify(reader, replay_log(reader))
    assert report.identical, report.first
