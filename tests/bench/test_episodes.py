"""Episode metrics recomputed from the log agree with what the simulator saw."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.episodes import evaluate_episode
from objnav.cli.main import main
from objnav.episode import EpisodeConfig
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode
from replay.errors import ReplayError
from tests.recorders.sim.scenes import ONE_ROOM, write


def test_metrics_match_the_episode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = write(tmp_path, ONE_ROOM)
    log = tmp_path / "e.mcap"
    with LogWriter(log) as writer:
        result = run_episode(EpisodeConfig(scene=str(scene), seed=0, max_time_s=120.0,
                                           min_start_distance_m=1.5,
                                           camera=CameraConfig(width=96, height=72)), writer)
    metrics = evaluate_episode(log)
    assert metrics.success and result.outcome.value == "success"
    assert metrics.time_s == pytest.approx(result.time_s)
    assert metrics.path_length_m == pytest.approx(result.path_length_m, abs=0.05)
    assert metrics.shortest_path_m == pytest.approx(result.shortest_path_m)
    assert 0 < metrics.spl <= 1 and metrics.distance_to_goal_m == 0.0
    assert metrics.cause == "" and metrics.decisions >= 1
    assert main(["eval", "episode", str(log), "--json"]) == 0
    assert '"success": true' in capsys.readouterr().out


def test_a_log_that_is_not_a_sim_log(synthetic_log: Path) -> None:
    with pytest.raises(ReplayError, match=r"needs config\.json and scene\.toml"):
        evaluate_episode(synthetic_log)
