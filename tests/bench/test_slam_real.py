"""The SLAM on real RGB-D without wheel odometry: the first 2 s of TUM freiburg1_rpy (60 real
Kinect frames of fast hand-held rotation, shipped in tests/data), scored as the benchmark scores
them, against the issue's targets; and
`objnav bench slam --real` on a few of them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bench.slam_real import (
    TARGET_ATE_M,
    TARGET_RPE_DEG_PER_S,
    TARGET_RPE_M_PER_S,
    TUM_CAMERAS,
    ObjnavSlam,
    TumSequence,
    _load,
    camera_for,
    read_tum_folder,
)
from objnav.cli.main import main
from objnav.evaluation.metrics import evaluate_trajectories
from objnav.evaluation.trajectory import Trajectory
from objnav.slam.geometry import pose_from_matrix
from replay.errors import ReplayError

# The first 2 s of the real sequence, shipped with the tests (tests/data/tum-fr1_rpy-2s/README.md).
RPY = Path(__file__).resolve().parents[1] / "data" / "tum-fr1_rpy-2s"


@pytest.fixture(scope="module")
def sequence() -> TumSequence:
    return read_tum_folder(RPY)


def track(sequence: TumSequence, frames: int | None = None) -> Trajectory:
    slam = ObjnavSlam(camera_for(RPY, None))
    chosen = sequence.frames[:frames]
    poses = [pose_from_matrix(slam.track(f.stamp_s, *_load(f))) for f in chosen]
    assert slam.lost == 0
    return Trajectory.from_samples([f.stamp_s for f in chosen], [p.position for p in poses],
                                   [p.orientation for p in poses], "objnav")


def test_the_folder_is_read_as_the_benchmark_pairs_it(sequence: TumSequence) -> None:
    assert len(sequence.frames) == 60
    first = sequence.frames[0]
    assert first.stamp_s == 1305031229.528748
    assert first.rgb.name == "1305031229.528748.jpg" and first.depth.name == "1305031229.528784.png"
    assert all(abs(float(f.depth.stem) - f.stamp_s) <= 0.02 for f in sequence.frames)
    assert len({f.depth for f in sequence.frames}) == 60  # one to one
    assert sequence.groundtruth.stamps[0] < first.stamp_s
    rgb, depth_mm = _load(first)
    assert rgb.shape == (480, 640, 3) and depth_mm.shape == (480, 640)
    assert camera_for(RPY, None) is TUM_CAMERAS["tum-fr1"]


def test_tracking_without_odometry_on_real_frames(sequence: TumSequence) -> None:
    evaluation = evaluate_trajectories(sequence.groundtruth, track(sequence), max_diff_s=0.02)
    second = evaluation.rpe_per_second
    assert second is not None and len(evaluation.ate.matches) == 60
    assert second.translation_m.rmse <= TARGET_RPE_M_PER_S
    assert evaluation.ate.translation_m.rmse <= TARGET_ATE_M
    assert second.rotation_deg.rmse <= TARGET_RPE_DEG_PER_S
    frame = evaluation.rpe_per_frame
    assert frame is not None and frame.rotation_deg.rmse < 0.6


def test_the_same_frames_give_the_same_poses_to_the_bit(sequence: TumSequence) -> None:
    first, second = track(sequence, 20), track(sequence, 20)
    assert first.positions.tobytes() == second.positions.tobytes()
    assert first.quaternions.tobytes() == second.quaternions.tobytes()


def test_bench_slam_real_prints_the_slam_and_both_baselines(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # A folder of the first 12 frames, in TUM's layout.
    folder = tmp_path / "rgbd_dataset_freiburg1_part"
    for name in ("rgb", "depth"):
        (folder / name).mkdir(parents=True)
        lines = (RPY / f"{name}.txt").read_text().splitlines()
        kept = [line for line in lines if line.startswith("#")]
        kept += [line for line in lines if not line.startswith("#")][:12]
        (folder / f"{name}.txt").write_text("\n".join(kept) + "\n")
        for line in kept[3:]:
            shutil.copy(RPY / line.split()[1], folder / line.split()[1])
    shutil.copy(RPY / "groundtruth.txt", folder / "groundtruth.txt")
    assert main(["bench", "slam", "--real", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "12 frames 640x480" in out
    for name in ("objnav SLAM (no odometry)", "OpenCV ORB (1500) + PnP RANSAC",
                 "OpenCV 5 cv2.Odometry RGB_DEPTH"):
        assert name in out
    assert "objnav / OpenCV 5 cv2.Odometry RGB_DEPTH: RPE/s rotation" in out
    assert "of the 33 ms target" in out


def test_bad_folders_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "slam", "--real", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "rgb.txt" in err
    with pytest.raises(ReplayError, match="give --camera"):
        camera_for(tmp_path, None)
    with pytest.raises(ReplayError, match="not one of tum-fr1"):
        camera_for(tmp_path, "kinect2")
