"""`objnav record sim`, `objnav scene …` and `objnav bench sim` from the command line."""

from __future__ import annotations

from pathlib import Path

import cv2
import pytest

from tests.objnav.cli.test_cli import assert_one_line_error, run


def test_record_sim_writes_log_png_and_one_line(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path) -> None:
    log = tmp_path / "cup-3.mcap"
    code, out, _ = run(capsys, "record", "sim", "--scene", "apartment", "--target", "cup",
                       "--strategy", "random", "--seed", "3", "--max-time", "3", "--width", "96",
                       "--height", "72", "-o", log)
    assert code == 0
    assert out.strip().splitlines() == [f"{log}: timeout after 3.0 s (never saw the target), "
                                        f"path {out.split('path ')[1].split()[0]} m"]
    assert log.exists() and log.with_suffix(".png").exists()
    code, out, _ = run(capsys, "info", log)
    assert "/camera/instances" in out and "scene.toml" in out
    code, _, err = run(capsys, "record", "sim", "--max-time", "1", "-o", log)
    assert_one_line_error(code, err, str(log), "exists")


@pytest.mark.parametrize(("args", "message"), [
    (["--scene", "castle"], "castle: no such scene"),
    (["--target", "giraffe"], "no 'giraffe' in the scene"),
    (["--width", "2000"], "--width: 2000 is out of range (must be in 16..640)"),
    (["--camera-rate", "3"], "multiple of the camera rate"),
])
def test_record_sim_bad_input(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                              args: list[str], message: str) -> None:
    log = tmp_path / "x.mcap"
    code, _, err = run(capsys, "record", "sim", "--max-time", "1", "-o", log, *args)
    assert_one_line_error(code, err, message)
    assert not log.exists()


def test_scene_check_and_bad_scene(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, _ = run(capsys, "scene", "check", "apartment")
    assert code == 0 and "valid: 4 rooms" in out and "1 connected free region" in out
    bad = tmp_path / "bad.toml"
    bad.write_text('[[rooms]]\nname = "a"\ntype = "attic"\nmin = [0, 0]\nmax = [1, 1]\n')
    code, _, err = run(capsys, "scene", "check", bad)
    assert_one_line_error(code, err, f"{bad}:1: rooms[0] (a): unknown room type 'attic'")


def test_scene_render(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rgb, depth = tmp_path / "v.png", tmp_path / "d.png"
    code, _, _ = run(capsys, "scene", "render", "apartment", "--at", "3.2", "7.6", "3.1416",
                     "-o", rgb, "--depth", depth, "--width", "160", "--height", "120")
    assert code == 0
    image = cv2.imread(str(rgb))
    assert image is not None and image.shape == (120, 160, 3)
    assert cv2.imread(str(depth)) is not None
    code, _, err = run(capsys, "scene", "render", "apartment", "--at", "3.2", "7.6", "0",
                       "-o", rgb)
    assert_one_line_error(code, err, str(rgb), "exists")


def test_record_sim_semantic_attaches_the_model(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path) -> None:
    log = tmp_path / "semantic.mcap"
    code, out, _ = run(capsys, "record", "sim", "--strategy", "semantic", "--model", "default",
                       "--max-time", "4", "--width", "96", "--height", "72", "-o", log)
    assert code == 0
    code, out, _ = run(capsys, "info", log)
    assert "semantic_model.json" in out and "strategy         semantic" in out
    code, out, _ = run(capsys, "replay", log, "--verify")
    assert code == 0 and "identical" in out
    code, _, err = run(capsys, "record", "sim", "--strategy", "semantic", "--model", "nope",
                       "-o", tmp_path / "x.mcap")
    assert_one_line_error(code, err, "nope: no such model")
    assert not (tmp_path / "x.mcap").exists()


def test_record_sim_settings_and_odometry_noise_go_into_the_configuration(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    import json

    from replay.reader import LogReader

    configs = {}
    for name, extra in (("default", []), ("set", ["--set", "policy_on_map=false",
                                                  "--set", "robot.odom_noise_per_m=0.01",
                                                  "--odometry-noise", "3"])):
        log = tmp_path / f"{name}.mcap"
        code, _, err = run(capsys, "record", "sim", "--max-time", "1", "--width", "96",
                           "--height", "72", "-o", log, *extra)
        assert code == 0, err
        with LogReader(log) as reader:
            attached = reader.attachment("config.json")
        assert attached is not None
        configs[name] = json.loads(attached)
    assert configs["default"]["policy_on_map"] is True
    assert configs["default"]["robot"]["odom_error_scale"] == 1.0
    assert configs["set"]["policy_on_map"] is False
    assert configs["set"]["robot"]["odom_error_scale"] == 3.0
    assert configs["set"]["robot"]["odom_noise_per_m"] == 0.01
    code, _, err = run(capsys, "record", "sim", "-o", tmp_path / "x.mcap", "--set", "camera.lens=2")
    assert code == 2
    assert_one_line_error(code, err, "--set", "unknown setting 'lens'")
    assert not (tmp_path / "x.mcap").exists()
