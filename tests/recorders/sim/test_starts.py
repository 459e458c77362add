"""Start poses a robot can leave: drawn only where its footprint is free and a path as wide as
the robot plus clearance reaches the target, the same as before wherever the old draw was
such a start; and every strategy drives away from starts drawn in generated apartments."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from objnav.episode import EpisodeConfig, Localisation
from objnav.episode import episode_seeds as _seeds
from objnav.policy import POLICIES, Strategy
from objnav.world.camera import CameraConfig
from objnav.world.errors import EpisodeError
from objnav.world.geometry import clearance
from objnav.world.reachability import free_space
from objnav.world.scene import dump_scene, load_scene, resolve_scene
from objnav.world.starts import sample_start, target_footprints
from recorders.sim.episode import run_episode
from recorders.sim.generator import generate_scene
from recorders.sim.paths import shortest_path_length, wall_cells
from tests.objnav.world.test_reachability import POCKET, in_pocket
from tests.recorders.sim.scenes import write

RADIUS = 0.18


def draw(scene_name: str | Path, target: str, seed: int) -> tuple[float, float, float]:
    scene = load_scene(resolve_scene(str(scene_name)))
    start = sample_start(free_space(scene, RADIUS), target_footprints(scene, target),
                         np.random.default_rng(_seeds(seed)[0]), 3.0, 1.0)
    return round(start.x, 3), round(start.y, 3), round(start.yaw, 4)


def test_the_apartment_starts_drawn_before_stay_the_same() -> None:
    # Drawn before starts had to be leavable (every one of them was): the README's and the
    # benchmark's episodes start where they started.
    assert [draw("apartment", "cup", s) for s in range(4)] == [
        (4.025, 12.275, -1.154), (6.225, 0.775, -2.0462), (1.875, 6.875, -2.2201),
        (6.075, 10.875, -0.7623)]
    assert [draw("apartment", "teddy bear", s) for s in range(4)] == [
        (0.625, 9.475, -1.154), (6.675, 0.725, -2.0462), (2.175, 3.425, -2.2201),
        (4.275, 7.725, -0.7623)]


def test_a_start_in_a_pocket_is_drawn_again(tmp_path: Path) -> None:
    path = write(tmp_path, POCKET)
    starts = [draw(path, "cup", s) for s in range(60)]
    assert not any(in_pocket(x, y) for x, y, _ in starts)
    assert len(set(starts)) == len(starts)


def test_a_start_drawn_inside_furniture_is_drawn_again(tmp_path: Path) -> None:
    # generated-3006, keyboard, seed 1: the old draw put the robot's centre 0.155 m from a
    # piece of furniture (its footprint inside it), where it could not move.
    path = tmp_path / "g.toml"
    path.write_text(dump_scene(generate_scene(3006)))
    scene = load_scene(path)
    assert clearance(scene.obstacles(), 1.925, 0.825) < RADIUS  # the old start
    x, y, _ = draw(path, "keyboard", 1)
    assert clearance(scene.obstacles(), x, y) >= RADIUS
    assert (x, y) != (1.925, 0.825)


def test_a_target_seen_only_through_a_wall_has_no_start(tmp_path: Path) -> None:
    # generated-3006's teddy bear: free cells lie within the success radius of it, but all of
    # them behind a wall. Starts were drawn for it, and every episode failed: the shortest-path
    # metric (rightly) counts no such cell as a goal.
    path = tmp_path / "g.toml"
    path.write_text(dump_scene(generate_scene(3006)))
    scene = load_scene(path)
    space = free_space(scene, RADIUS)
    bears = target_footprints(scene, "teddy bear")
    assert any(space.regions_near(bear, 1.0) for bear in bears)
    assert not any(space.viewing(bear, 1.0).any() for bear in bears)
    assert not space.leavable(bears, 1.0).any()
    with pytest.raises(EpisodeError, match="sees it past the walls"):
        draw(path, "teddy bear", 0)
    # An episode says so before the simulator starts, naming the scene file and the target.
    with pytest.raises(EpisodeError, match=r"g\.toml: teddy bear: no start pose"):
        run_episode(EpisodeConfig(scene=str(path), target="teddy bear"))


def test_every_leavable_start_has_a_shortest_path(tmp_path: Path) -> None:
    # The sampler and the SPL metric agree on where an episode can end.
    # (generated-3006's teddy bear among them: before, its leavable cells had none.)
    rng = np.random.default_rng(7)
    checked = 0
    for seed in (3000, 3003, 3006):
        scene = generate_scene(seed)
        space = free_space(scene, RADIUS)
        walls = wall_cells(scene, space)
        for target in ("cup", "keyboard", "teddy bear", "mouse"):
            targets = target_footprints(scene, target)
            rows, cols = np.nonzero(space.leavable(targets, 1.0))
            for k in rng.choice(len(rows), size=min(5, len(rows)), replace=False):
                x, y = space.centre(int(rows[k]), int(cols[k]))
                assert math.isfinite(shortest_path_length(space, x, y, targets, 1.0, walls)), (
                    seed, target, x, y)
                checked += 1
    assert checked == 55  # eleven of the twelve targets have leavable cells


SCENES = (3000, 3001, 3002, 3004, 3006)  # generated apartments: two starts each
MOVE_TIME_S = 9.0  # semantic-frontier looks round before it drives (up to 7 s)


@pytest.fixture(scope="module")
def apartments(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("apartments")
    paths = []
    for seed in SCENES:
        path = folder / f"generated-{seed}.toml"
        path.write_text(dump_scene(generate_scene(seed)))
        paths.append(path)
    return paths


@pytest.mark.parametrize("strategy", list(POLICIES))
def test_every_strategy_drives_away_from_drawn_starts(apartments: list[Path],
                                                      strategy: Strategy) -> None:
    camera = CameraConfig(width=96, height=72)
    for index, path in enumerate(apartments):
        target = "cup" if index % 2 == 0 else "keyboard"
        for seed in (2 * index, 2 * index + 1):
            episode = run_episode(EpisodeConfig(
                scene=str(path), target=target, strategy=strategy, seed=seed,
                max_time_s=MOVE_TIME_S, camera=camera, localisation=Localisation.ODOMETRY,
                mapping=False))
            start = episode.start
            away = max(math.hypot(x - start.x, y - start.y) for _, x, y in episode.trajectory)
            assert away > 0.1, (strategy.value, path.name, seed, away)
