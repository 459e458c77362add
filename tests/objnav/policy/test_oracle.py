"""The oracle: what it is given, and that it drives the shortest way to the target and faces it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from objnav.episode import EpisodeConfig, ground_truth
from objnav.messages import convert as c
from objnav.policy import PolicyConfig, PolicyError, Strategy, make_policy
from objnav.policy.base import GroundTruth, SearchRevision
from objnav.world.camera import CameraConfig
from objnav.world.scene import load_scene
from recorders.sim.episode import Outcome, run_episode
from tests.objnav.policy.observations import observe
from tests.recorders.sim.scenes import ONE_ROOM, write

SMALL_CAMERA = CameraConfig(width=128, height=96)


def test_map_and_scene_frames_convert_both_ways() -> None:
    truth = GroundTruth(start=(2.0, 1.0, math.pi / 2), free=np.ones((2, 2), dtype=bool),
                        origin=(0.0, 0.0), resolution=0.05, targets=(), success_radius_m=1.0)
    x, y, yaw = truth.from_map(1.0, 0.0, 0.0)  # 1 m ahead of a robot facing north
    assert (round(x, 9), round(y, 9), round(yaw, 9)) == (2.0, 2.0, round(math.pi / 2, 9))
    assert tuple(round(v, 9) for v in truth.to_map(2.0, 2.0)) == (1.0, 0.0)


def test_the_oracle_needs_the_ground_truth() -> None:
    with pytest.raises(PolicyError, match="ground truth"):
        make_policy(Strategy.ORACLE, PolicyConfig(target="cup"), np.random.default_rng(0))


def test_it_knows_the_start_the_episode_draws(tmp_path: Path) -> None:
    scene_file = write(tmp_path, ONE_ROOM)
    config = EpisodeConfig(scene=str(scene_file), strategy=Strategy.ORACLE, seed=3,
                           max_time_s=0.5, min_start_distance_m=1.5, camera=SMALL_CAMERA)
    truth = ground_truth(config, load_scene(scene_file))
    result = run_episode(config)
    assert truth.start == (result.start.x, result.start.y, result.start.yaw)
    assert truth.targets == ((3.0, 2.0, 0.1, 0.1, 0.0),)


def test_the_oracle_takes_the_shortest_way_and_faces_the_target(tmp_path: Path) -> None:
    scene_file = write(tmp_path, ONE_ROOM)
    config = EpisodeConfig(scene=str(scene_file), strategy=Strategy.ORACLE, seed=0,
                           max_time_s=60.0, min_start_distance_m=1.5, camera=SMALL_CAMERA)
    result = run_episode(config)
    assert result.outcome is Outcome.SUCCESS, result.summary_line()
    assert result.path_length_m <= result.shortest_path_m * 1.25 + 0.2
    assert result.spl > 0.75
    assert result.decisions >= 1


def test_within_reach_it_turns_to_face_the_target() -> None:
    free = np.ones((80, 80), dtype=bool)  # 4 m x 4 m open
    truth = GroundTruth(start=(1.3, 2.0, 0.0), free=free, origin=(0.0, 0.0), resolution=0.05,
                        targets=((2.0, 2.0, 0.1, 0.1, 0.0),), success_radius_m=1.0)
    policy = make_policy(Strategy.ORACLE, PolicyConfig(target="cup", ground_truth=truth),
                         np.random.default_rng(0))
    first = policy.act(observe(0, 0.0, 0.0, math.pi / 2))  # facing north, 0.65 m from it
    assert first.decision is not None and first.decision.mode is c.DecisionMode.STOP
    assert first.velocity.linear == 0 and first.velocity.angular < 0  # turns right, to the east
    assert first.plan is not None
    facing = policy.act(observe(0.1, 0.0, 0.0, 0.0))
    assert facing.velocity == c.Velocity()


def test_depth_points_fitted_to_the_scene_undo_odometry_drift() -> None:
    from objnav.policy.oracle import SceneLocaliser

    res = 0.05
    obstacles = np.zeros((100, 100), dtype=bool)  # a 5 m x 5 m room, walls 0.1 m thick
    obstacles[:2, :] = obstacles[-2:, :] = obstacles[:, :2] = obstacles[:, -2:] = True
    obstacles[40:60, 60:70] = True  # and a cupboard, so that no direction is unconstrained
    truth = GroundTruth(start=(0.0, 0.0, 0.0), free=~obstacles, origin=(0.0, 0.0), resolution=res,
                        targets=(), success_radius_m=1.0, obstacles=obstacles)
    rows, cols = np.nonzero(obstacles)
    surface = np.column_stack([(cols + 0.5) * res, (rows + 0.5) * res])
    true_pose = (2.0, 2.5, 0.0)
    believed = (2.12, 2.41, 0.04)  # where the drifting odometry puts the robot
    cos, sin = math.cos(believed[2] - true_pose[2]), math.sin(believed[2] - true_pose[2])
    # The same points as the robot sees them, placed through the believed pose.
    relative = surface - true_pose[:2]
    seen = np.column_stack([believed[0] + cos * relative[:, 0] - sin * relative[:, 1],
                            believed[1] + sin * relative[:, 0] + cos * relative[:, 1]])
    localiser = SceneLocaliser(truth)
    for _ in range(30):
        c = localiser.correction
        placed = np.column_stack([c[0, 0] * seen[:, 0] + c[0, 1] * seen[:, 1] + c[0, 2],
                                  c[1, 0] * seen[:, 0] + c[1, 1] * seen[:, 1] + c[1, 2]])
        localiser.fit(placed, localiser.pose(*believed)[:2])
    x, y, yaw = localiser.pose(*believed)
    assert math.hypot(x - true_pose[0], y - true_pose[1]) < 0.03
    assert abs(yaw - true_pose[2]) < 0.01


def test_its_goal_zone_holds_only_cells_that_see_the_target() -> None:
    from objnav.policy.oracle import visible_cells

    res = 0.05
    obstacles = np.zeros((80, 80), dtype=bool)  # 4 m x 4 m
    obstacles[36:44, 36:44] = True  # a table round the cup at (2.0, 2.0)
    obstacles[30:50, 50:52] = True  # a screen east of it: x 2.5 to 2.6, y 1.5 to 2.5
    truth = GroundTruth(start=(0.5, 0.5, 0.0), free=~obstacles, origin=(0.0, 0.0), resolution=res,
                        targets=((2.0, 2.0, 0.1, 0.1, 0.0),), success_radius_m=1.0,
                        obstacles=obstacles)
    xs = (np.arange(80) + 0.5) * res
    gx, gy = np.meshgrid(xs, xs)
    seeing = visible_cells(truth, gx, gy, np.ones((80, 80), dtype=bool))
    assert seeing[40, 20]  # west, (1.0, 2.0): across the table only
    assert not seeing[40, 56]  # east, (2.8, 2.0): behind the screen
    assert seeing[10, 56]  # south-east, (2.8, 0.5): past the screen's end
    policies = {revision: make_policy(Strategy.ORACLE, PolicyConfig(
        target="cup", ground_truth=truth, search_revision=revision), np.random.default_rng(0))
        for revision in SearchRevision}
    behind = policies[SearchRevision.ORIGINAL].act(observe(0, 2.3, 1.5, 0.0))  # map frame
    assert behind.decision is not None and behind.decision.mode is c.DecisionMode.STOP
    elsewhere = policies[SearchRevision.SIDES_FIRST].act(observe(0, 2.3, 1.5, 0.0))
    assert elsewhere.decision is not None
    assert elsewhere.decision.mode is c.DecisionMode.APPROACH_TARGET  # not there yet


def test_from_given_up_kept_a_drive_that_makes_no_progress_gives_the_zone_up() -> None:
    truth = GroundTruth(start=(0.5, 2.0, 0.0), free=np.ones((80, 120), dtype=bool),
                        origin=(0.0, 0.0), resolution=0.05, targets=((3.0, 2.0, 0.1, 0.1, 0.0),),
                        success_radius_m=1.0)
    decisions: dict[SearchRevision, list[str]] = {}
    for revision in (SearchRevision.SIDES_NEAR, SearchRevision.GIVEN_UP_KEPT):
        policy = make_policy(Strategy.ORACLE, PolicyConfig(
            target="cup", ground_truth=truth, search_revision=revision), np.random.default_rng(0))
        # Held in place 1.5 m short of the zone (blocked by what the oracle's map lacks).
        made = [policy.act(observe(0.1 * step, 0.0, 0.0, 0.0)).decision for step in range(120)]
        decisions[revision] = [d.reason for d in made if d is not None]
    assert len(decisions[SearchRevision.SIDES_NEAR]) == 1  # the first plan only
    assert len(decisions[SearchRevision.GIVEN_UP_KEPT]) == 2
    assert decisions[SearchRevision.GIVEN_UP_KEPT][1].startswith("no way on to the cup")


def test_from_given_up_kept_walls_block_the_view_even_where_the_target_s_bed_touches_one() -> None:
    from objnav.policy.oracle import visible_cells

    res = 0.05
    walls = np.zeros((80, 80), dtype=bool)  # 4 m x 4 m
    walls[:, :2] = True  # the west wall, x 0 to 0.1
    walls[50:52, :] = True  # a wall across at y 2.5 to 2.6, the next room north of it
    obstacles = walls.copy()
    obstacles[20:46, 2:40] = True  # a bed against the west wall: x 0.1 to 2.0, y 1.0 to 2.3
    truth = GroundTruth(start=(3.0, 0.5, 0.0), free=~obstacles, origin=(0.0, 0.0), resolution=res,
                        targets=((1.0, 2.0, 0.2, 0.2, 0.0),), success_radius_m=1.0,
                        obstacles=obstacles, walls=walls)
    xs = (np.arange(80) + 0.5) * res
    gx, gy = np.meshgrid(xs, xs)
    cells = np.zeros((80, 80), dtype=bool)
    cells[56, 20] = True  # (1.0, 2.8): in the next room, 0.7 m from the teddy bear
    cells[10, 20] = True  # (1.0, 0.5): beside the bed, in its room
    before = visible_cells(truth, gx, gy, cells)
    assert before[56, 20]  # the walls, joined to the bed, counted as what holds it up
    after = visible_cells(truth, gx, gy, cells, walls_block=True)
    assert not after[56, 20] and after[10, 20]
