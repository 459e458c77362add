"""Rendering: intrinsics match the field of view, depth matches geometry, masks match detections."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from objnav.perception import CameraFrame, OracleDetector
from objnav.world.camera import CameraConfig
from objnav.world.scene import load_scene
from recorders.sim.world import SimWorld, instance_table
from tests.recorders.sim.scenes import EMPTY_ROOM, ONE_ROOM, write


def test_intrinsics_match_the_field_of_view() -> None:
    for width, height, hfov in [(320, 240, math.pi / 3), (640, 480, math.pi / 3), (320, 240, 1.2)]:
        k = CameraConfig(width=width, height=height, hfov_rad=hfov).intrinsics
        assert 2 * math.atan((width / 2) / k.fx) == pytest.approx(hfov)
        assert k.fx == pytest.approx(k.fy)
        assert (k.cx, k.cy) == ((width - 1) / 2, (height - 1) / 2)
    with pytest.raises(ValueError, match="outside"):
        CameraConfig(width=1280, height=960)


@pytest.mark.parametrize("distance", [1.0, 2.5, 4.0])
def test_depth_of_a_wall_at_a_known_distance(tmp_path: Path, distance: float) -> None:
    scene = load_scene(write(tmp_path, EMPTY_ROOM))
    camera = CameraConfig(pitch_rad=0.0)
    wall_face = 6.0 - scene.wall_thickness / 2  # the east wall's inner face
    with SimWorld(scene, camera, np.random.default_rng(0)) as world:
        frame = world.render(wall_face - distance, 2.0, 0.0)
    centre = frame.depth_mm[camera.height // 2 - 2:camera.height // 2 + 2,
                            camera.width // 2 - 2:camera.width // 2 + 2]
    assert np.all(np.abs(centre.astype(float) - distance * 1000) <= 3)
    with SimWorld(scene, CameraConfig(), np.random.default_rng(0)) as world:  # tilted down
        tilted = world.render(wall_face - distance, 2.0, 0.0)
    pitch, height = CameraConfig().pitch_rad, CameraConfig().height_m
    if distance * np.tan(pitch) < height - 0.1:  # the tilted axis meets the wall, not the floor
        expected = distance / np.cos(pitch)  # z-depth along the tilted axis
        assert abs(float(tilted.depth_mm[120, 160]) - expected * 1000) <= 4
    assert frame.rgb.shape == (240, 320, 3) and frame.rgb.dtype == np.uint8
    assert np.all(frame.instances == 0)  # walls and floor are background


def test_depth_outside_the_range_is_zero(tmp_path: Path) -> None:
    long_room = EMPTY_ROOM.replace("max = [6.0, 4.0]", "max = [14.0, 4.0]")
    scene = load_scene(write(tmp_path, long_room))
    with SimWorld(scene, CameraConfig(), np.random.default_rng(0)) as world:
        frame = world.render(1.0, 2.0, 0.0)  # the far wall is 12.95 m away
    assert frame.depth_mm[20, 160] == 0
    assert frame.depth_mm[239, 160] > 0  # the floor nearby is in range


def test_depth_noise_is_seeded(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, EMPTY_ROOM))
    noisy = CameraConfig(depth_noise=True)
    frames = []
    for seed in (1, 1, 2):
        with SimWorld(scene, noisy, np.random.default_rng(seed)) as world:
            frames.append(world.render(2.0, 2.0, 0.0).depth_mm)
    assert np.array_equal(frames[0], frames[1])
    assert not np.array_equal(frames[0], frames[2])


def test_instance_masks_agree_with_detections(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, ONE_ROOM))
    camera = CameraConfig(height_m=0.9, pitch_rad=0.0)  # level, just above the table top
    with SimWorld(scene, camera, np.random.default_rng(0)) as world:
        frame = world.render(1.2, 2.0, 0.0)
        classes = instance_table(world.instances)
    assert classes == {1: "dining table", 2: "cup"}
    # Walls and floor are background: the top rows show the far wall, the edges the side walls.
    assert np.all(frame.instances[:10] == 0)
    assert np.all(frame.instances[:, :10] == 0) and np.all(frame.instances[:, -10:] == 0)
    assert 0 < np.count_nonzero(frame.instances) < frame.instances.size // 2
    detections = OracleDetector(classes).detect(CameraFrame(
        0, camera.intrinsics, frame.rgb, frame.depth_mm, frame.instances))
    by_class = {d.class_name: d for d in detections}
    assert set(by_class) == {"dining table", "cup"}
    for detection in detections:
        ys, xs = np.nonzero(frame.instances == int(detection.instance_id))
        assert detection.box == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
        assert detection.pixels == xs.size
    # The cup stands 1.8 m ahead, on the optical axis: its box is centred and its depth right.
    cup = by_class["cup"]
    assert abs(cup.centre[0] - camera.intrinsics.cx) < 3
    assert cup.position is not None and cup.position[2] == pytest.approx(1.8 - 0.05, abs=0.05)


def test_culling_never_changes_a_pixel() -> None:
    from objnav.paths import datasets_dir
    from objnav.world.reachability import free_space

    scene = load_scene(datasets_dir() / "scenes" / "apartment.toml")
    camera = CameraConfig(width=160, height=120)
    space = free_space(scene, 0.18)
    rows, cols = np.nonzero(space.free)
    rng = np.random.default_rng(5)
    with SimWorld(scene, camera, np.random.default_rng(0), cull=True) as culled, \
            SimWorld(scene, camera, np.random.default_rng(0), cull=False) as full:
        for _ in range(40):
            i = int(rng.integers(len(rows)))
            x, y = space.centre(int(rows[i]), int(cols[i]))
            yaw = float(rng.uniform(-math.pi, math.pi))
            a, b = culled.render(x, y, yaw), full.render(x, y, yaw)
            assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth_mm, b.depth_mm)
            assert np.array_equal(a.instances, b.instances)


def test_the_scene_gives_the_simulators_instance_table(tmp_path: Path) -> None:
    scene = load_scene(write(tmp_path, ONE_ROOM))
    with SimWorld(scene, CameraConfig(width=32, height=24), np.random.default_rng(0)) as world:
        assert instance_table(world.instances) == scene.instance_classes()
