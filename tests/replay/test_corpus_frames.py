"""Rebuilding the semantic model from the frames a recorded run saved on turns."""

from __future__ import annotations

from pathlib import Path

import pytest

from objnav.cli.main import main
from objnav.episode import EpisodeConfig
from objnav.messages import Topic, convert
from objnav.semantic.model import SemanticModel
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import run_episode
from replay.corpus_frames import saved_images
from replay.errors import ReplayError
from replay.reader import LogReader
from tests.recorders.sim.scenes import KITCHENETTE, write


@pytest.fixture(scope="module")
def turning_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("rebuild")
    scene = write(folder, KITCHENETTE)
    log = folder / "turns.mcap"
    with LogWriter(log) as writer:
        run_episode(EpisodeConfig(scene=str(scene), target="cup", seed=4, max_time_s=40.0,
                                  min_start_distance_m=1.5,
                                  camera=CameraConfig(width=128, height=96)), writer)
    return log


def test_saved_frames_carry_detections(turning_log: Path) -> None:
    with LogReader(turning_log) as reader:
        counts = {t.topic: t.count for t in reader.topics()}
    assert counts.get(Topic.CORPUS_FRAME, 0) >= 3
    images = saved_images([turning_log])
    assert len(images) == counts[Topic.CORPUS_FRAME]
    assert any(len(i.objects) >= 2 for i in images)
    redetected = saved_images([turning_log], redetect=True)
    assert [i.objects for i in redetected] == [i.objects for i in images]


def test_model_rebuild_from_logs(turning_log: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rebuilt.json"
    assert main(["model", "rebuild", str(turning_log), "--epochs", "5", "-o", str(out)]) == 0
    model = SemanticModel.load(out)
    assert len(model.classes) >= 2
    assert set(model.classes) <= {"cup", "bowl", "bottle", "chair", "dining table"}
    assert model.provenance[0]["rebuilt_from_logs"] == [str(turning_log)]
    updated = tmp_path / "updated.json"
    assert main(["model", "rebuild", str(turning_log), "--from", str(out), "--epochs", "5",
                 "-o", str(updated)]) == 0
    assert "updated with" in capsys.readouterr().out
    assert len(SemanticModel.load(updated).provenance) == 2
    assert main(["model", "rebuild", str(turning_log), "--from", "paper-office",
                 "-o", str(tmp_path / "x.json")]) == 1
    assert "has no training state" in capsys.readouterr().err


def test_a_log_without_saved_frames(tmp_path: Path) -> None:
    log = tmp_path / "plain.mcap"
    with LogWriter(log) as writer:
        writer.write(Topic.CMD_VEL, convert.twist_to_msg(convert.Velocity()), 1)
    with pytest.raises(ReplayError, match="no /corpus/frame topic"):
        saved_images([log])
