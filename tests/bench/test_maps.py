"""Map export (.bt and PNG), map evaluation against the scene, and the SLAM bench's plan."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.maps import Anchor, evaluate_map
from bench.slam_sim import measure_plan
from objnav.cli.main import main
from objnav.episode import EpisodeConfig, Localisation
from objnav.mapping import OccupancyOctree
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode


@pytest.fixture(scope="module")
def mapped_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("maps") / "episode.mcap"
    with LogWriter(path) as writer:
        run_episode(EpisodeConfig(seed=2, max_time_s=12.0, camera=CameraConfig(width=128, height=96)),
                    writer)
    return path


def test_map_export_writes_the_octree_the_run_built(mapped_log: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out, png = tmp_path / "map.bt", tmp_path / "grid.png"
    assert main(["map", "export", str(mapped_log), "-o", str(out), "--png", str(png)]) == 0
    octree = OccupancyOctree.read_binary(out)
    assert octree.resolution_m == pytest.approx(0.05) and octree.leaf_count > 1000
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "keyframes" in capsys.readouterr().out
    # Nothing is overwritten unless asked.
    before = out.read_bytes()
    assert main(["map", "export", str(mapped_log), "-o", str(out)]) == 1
    assert "exists" in capsys.readouterr().err and out.read_bytes() == before


def test_map_evaluation_scores_the_grid_against_the_scene(mapped_log: Path) -> None:
    metrics = evaluate_map(mapped_log)
    assert metrics.cells > 500
    assert 0.3 < metrics.occupied_iou <= 1.0 and metrics.free_precision > 0.6
    assert 0.0 < metrics.coverage < 0.5  # 12 s see a small part of the apartment
    first = evaluate_map(mapped_log, Anchor.FIRST_POSE)
    assert first.anchor is Anchor.FIRST_POSE and first.to_json()["anchor"] == "first"
    assert first.cells == metrics.cells and 0.3 < first.occupied_iou <= 1.0


def test_logs_without_a_map_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "odometry.mcap"
    with LogWriter(path) as writer:
        run_episode(EpisodeConfig(seed=2, max_time_s=2.0, camera=CameraConfig(width=64, height=48),
                                  localisation=Localisation.ODOMETRY, mapping=False), writer)
    assert main(["eval", "map", str(path)]) == 1
    assert main(["map", "export", str(path), "-o", str(tmp_path / "m.bt")]) == 1
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 2 and all("without mapping" in e and "odometry.mcap" in e for e in errors)
    assert not (tmp_path / "m.bt").exists()


def test_one_plan_crosses_the_apartment() -> None:
    milliseconds, length = measure_plan(repeats=1)
    assert milliseconds > 0 and length > 10.0
