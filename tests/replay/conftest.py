"""Small sim logs shared by the replay tests (recorded once per session, seeded)."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.episode import EpisodeConfig
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode

SHORT_RUN = EpisodeConfig(seed=2, max_time_s=8.0, camera=CameraConfig(width=128, height=96))


@pytest.fixture(scope="session")
def short_sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An 8 s random-search episode at 128x96: 41 frames, 81 control ticks, SLAM and mapping."""
    path = tmp_path_factory.mktemp("short-sim") / "short.mcap"
    with LogWriter(path) as writer:
        run_episode(SHORT_RUN, writer)
    return path
