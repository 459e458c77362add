"""The last metre (SearchRevision.SIDES_FIRST): the approach side chosen on the map before the
first try, and a creep given up on lack of progress, not after a fixed time."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from objnav.episode import EpisodeConfig
from objnav.mapping.grid import OCCUPIED
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.policy import Strategy
from objnav.policy.approach import APPROACH_FAR_M, APPROACH_NEAR_M, approach_spots, line_of_sight
from objnav.policy.base import Observation, PolicyConfig, SearchRevision
from objnav.policy.memory import ObjectMemory
from objnav.policy.navigation import (
    CLEARANCE_M,
    CREEP_MPS,
    CREEP_STALL_NS,
    DRIVE_STALL_NS,
    NEAR_STALL_NS,
    PATH_STALL_NS,
    Navigator,
    TargetRule,
)
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import EpisodeResult, Outcome, run_episode
from replay.reader import LogReader
from tests.objnav.policy.observations import map_grid, observe, room
from tests.recorders.sim.scenes import KITCHENETTE, write

# A 6 m x 6 m room (corner at 0, 0); a table (grown by the robot's radius) from x 1.0 to 2.6,
# y 2.6 to 3.4, the cup at its east end; a chair (grown) south of the table's east half, a
# free gap of 0.1 m between them.
TARGET = (2.3, 3.0)


def table_room() -> np.ndarray:
    cells = room(6.0, 6.0)
    cells[52:68, 20:52] = OCCUPIED  # the table
    cells[40:50, 36:52] = OCCUPIED  # the chair: x 1.8 to 2.6, y 2.0 to 2.5
    return cells


def crosses_the_chair(x: float, y: float) -> bool:
    for k in range(101):
        px, py = x + (TARGET[0] - x) * k / 100, y + (TARGET[1] - y) * k / 100
        if 1.85 <= px <= 2.55 and 2.05 <= py <= 2.45:  # clear of its edge cells
            return True
    return False


def test_a_line_into_what_the_target_stands_on_sees_it_one_through_something_else_does_not() -> None:
    grid = map_grid(table_room(), 0.0, 0.0)
    xs, ys = np.array([3.1, 2.3, 2.3, 2.3]), np.array([3.0, 3.8, 1.8, 2.55])
    visible, inside = line_of_sight(grid.occupied_cells, grid.origin, grid.resolution, xs, ys, TARGET)
    # East: into the table's end only; north: across the table's edge; south, beyond the chair:
    # through the chair, the gap, the table; in the gap itself: the table only.
    assert visible.tolist() == [True, True, False, True]
    assert 0.1 <= inside[0] <= 0.25  # 2.6 - 2.45 (the core round the target is not read)
    assert 0.1 <= inside[1] <= 0.3


def test_the_approach_side_is_chosen_before_the_first_try() -> None:
    grid = map_grid(table_room(), 0.0, 0.0)
    start = (2.2, 1.0)  # south of the chair
    spots = approach_spots(grid, start, TARGET, [], 0.18, CLEARANCE_M)
    assert spots
    assert [s.cost for s in spots] == sorted(s.cost for s in spots)
    for s in spots:
        assert APPROACH_NEAR_M <= math.hypot(s.x - TARGET[0], s.y - TARGET[1]) <= APPROACH_FAR_M
        assert not crosses_the_chair(s.x, s.y)  # every one sees the cup
        row, col = grid.index(np.array([s.x]), np.array([s.y]))
        assert grid.free_cells[int(row[0]), int(col[0])]
    best = spots[0]
    assert best.x > 2.6  # the table's east end: round the chair, not across it
    # Tried spots are not chosen again, and nothing is chosen through a wall.
    again = approach_spots(grid, start, TARGET, [(best.x, best.y)], 0.18, CLEARANCE_M)
    assert again and math.hypot(again[0].x - best.x, again[0].y - best.y) > 0.4
    walled = room(6.0, 6.0)
    walled[:, 50:56] = OCCUPIED
    assert approach_spots(map_grid(walled, 0.0, 0.0), (1.0, 3.0), (4.0, 3.0), [], 0.18,
                          CLEARANCE_M) == []


def creep(depth_of: float | None, seconds: float,
          revision: SearchRevision = SearchRevision.SIDES_FIRST) -> tuple[list[str], list[float]]:
    """The target rule at the east spot, facing the cup in view; the cup's depth stays
    ``depth_of`` (None: it shrinks 0.1 m/s, the creep gets closer). The notes published and
    their times."""
    grid = map_grid(table_room(), 0.0, 0.0)
    config = PolicyConfig(target="cup", search_revision=revision)
    navigator = Navigator(config)
    rule = TargetRule(config, navigator)
    memory = ObjectMemory()
    x, y = 3.1, 3.0
    notes, times = [], []
    for k in range(round(seconds * 10)):
        t = k / 10
        depth = depth_of if depth_of is not None else 0.8 - 0.01 * k
        o = observe(t, x, y, math.pi, [("cup", 7, TARGET)], grid=grid, front=math.inf, depth=depth)
        navigator.observe(o)
        memory.remember(o)
        step = rule.act(o, memory)
        assert step is not None
        if step.note is not None:
            notes.append(step.note)
            times.append(t)
    return notes, times


@pytest.mark.parametrize("revision", [SearchRevision.SIDES_FIRST, SearchRevision.SIDES_NEAR])
def test_a_creep_that_gets_no_closer_is_given_up_for_another_side(revision: SearchRevision) -> None:
    notes, times = creep(0.8, 8.0, revision)
    assert notes[0].startswith("approach side: 3.")  # the east end, where the robot stands
    given_up = [k for k, n in enumerate(notes) if "given up: no progress creeping" in n]
    assert given_up
    elapsed = times[given_up[0]] - times[0]
    assert CREEP_STALL_NS / 1e9 <= elapsed <= CREEP_STALL_NS / 1e9 + 0.5  # not the old 20 s
    assert any(n.startswith("approach side:") for n in notes[given_up[0] + 1:])  # the next one


@pytest.mark.parametrize("revision", [SearchRevision.SIDES_FIRST, SearchRevision.SIDES_NEAR])
def test_a_creep_that_gets_closer_goes_on(revision: SearchRevision) -> None:
    notes, _ = creep(None, 6.0, revision)
    assert not any("given up" in n for n in notes)


def centred_at(o: Observation, u: float) -> Observation:
    """``o`` with its detections' boxes centred at image column ``u`` (the camera's centre is
    at 31.5)."""
    return dataclasses.replace(o, detections=tuple(
        dataclasses.replace(d, box=(u - 2.0, 21.5, u + 2.0, 25.5)) for d in o.detections))


def held_short(revision: SearchRevision, seconds: float, x: float = 3.5,
               front: float = 0.4) -> list[tuple[float, str]]:
    """The target rule with the robot held at (``x``, 3.0), by default 0.33 m short of the spot
    it chose (east of the table, facing the cup 1.2 m off, what is ahead 0.4 m away: nearer
    than the stop distance, as the table's corner held the robot on the SLAM map): the notes
    published, with times."""
    grid = map_grid(table_room(), 0.0, 0.0)
    config = PolicyConfig(target="cup", search_revision=revision)
    navigator = Navigator(config)
    rule = TargetRule(config, navigator)
    memory = ObjectMemory()
    notes = []
    for k in range(round(seconds * 10)):
        o = centred_at(observe(k / 10, x, 3.0, math.pi, [("cup", 7, TARGET)], grid=grid,
                               front=front, depth=x - TARGET[0]), 31.5)
        navigator.observe(o)
        memory.remember(o)
        step = rule.act(o, memory)
        assert step is not None
        if step.note is not None:
            notes.append((k / 10, step.note))
    return notes


def test_a_spot_the_robot_cannot_get_nearer_to_counts_as_reached() -> None:
    # Revision 2: as near as it gets within SPOT_NEAR_M, it is there, aimed at the cup in view;
    # held at the stop distance short of it, the side is given up a moment later.
    notes = held_short(SearchRevision.SIDES_NEAR, 7.0)
    assert notes[0][1].startswith("approach side: 3.1")
    given_up = [(t, n) for t, n in notes if "given up" in n]
    assert given_up and "the way to it is blocked" in given_up[0][1]
    assert 2 * NEAR_STALL_NS / 1e9 <= given_up[0][0] <= 2 * NEAR_STALL_NS / 1e9 + 0.5
    # Revision 1 (as its logs replay): it drives at the spot until its drive stalls.
    old = [(t, n) for t, n in held_short(SearchRevision.SIDES_FIRST, 7.0) if "given up" in n]
    assert old and "no progress driving there" in old[0][1]
    assert old[0][0] >= DRIVE_STALL_NS / 1e9


def test_a_drive_to_the_spot_that_gets_nowhere_is_given_up_sooner_from_revision_2() -> None:
    # 1.2 m from the spot, commanded forward and not moving (pressed against what the map does
    # not show): neither nearer in a straight line nor along the plan.
    for revision, stall_ns in ((SearchRevision.SIDES_FIRST, DRIVE_STALL_NS),
                               (SearchRevision.SIDES_NEAR, PATH_STALL_NS)):
        notes = held_short(revision, 7.0, x=4.4, front=math.inf)
        given_up = [(t, n) for t, n in notes if "given up" in n]
        assert given_up and "no progress driving there" in given_up[0][1], notes
        assert stall_ns / 1e9 <= given_up[0][0] <= stall_ns / 1e9 + 0.5, notes


def test_at_the_spot_the_creep_drives_straight_at_the_target_in_view() -> None:
    # Revision 2: the cup in view a little left of the image's centre, 1.2 m off, what is ahead
    # 0.6 m off (beyond the stop distance): forward at the creep's speed, turning toward it by
    # its place in the image; with what is ahead at the stop distance, turning only.
    grid = map_grid(table_room(), 0.0, 0.0)
    config = PolicyConfig(target="cup", search_revision=SearchRevision.SIDES_NEAR)
    for front, linear in ((0.6, CREEP_MPS), (0.4, 0.0)):
        navigator = Navigator(config)
        rule = TargetRule(config, navigator)
        memory = ObjectMemory()
        for k in range(5):
            o = centred_at(observe(k / 10, 3.1, 3.0, math.pi, [("cup", 7, TARGET)], grid=grid,
                                   front=front, depth=1.2), 29.5)
            navigator.observe(o)
            memory.remember(o)
            step = rule.act(o, memory)
            assert step is not None
        assert step.velocity.linear == pytest.approx(linear)
        assert step.velocity.angular > 0  # the cup is left of the centre


def _kitchenette_cup(tmp_path: Path, strategy: Strategy, max_time_s: float, on_map: bool,
                     revision: SearchRevision) -> tuple[EpisodeResult, Path]:
    """The kitchenette's cup from seed 2's start (1.5 m or more away), at 128x96."""
    scene = write(tmp_path, KITCHENETTE)
    log = tmp_path / "episode.mcap"
    with LogWriter(log) as writer:
        result = run_episode(EpisodeConfig(
            scene=str(scene), strategy=strategy, target="cup", seed=2, max_time_s=max_time_s,
            min_start_distance_m=1.5, camera=CameraConfig(width=128, height=96),
            policy_on_map=on_map, search_revision=revision), writer)
    return result, log


@pytest.mark.parametrize("on_map", [False, True])
def test_a_robot_that_sees_the_cup_reaches_it_from_the_side_it_chose(tmp_path: Path,
                                                                     on_map: bool) -> None:
    # The cup at the table's west end, a chair at its south side; on the odometry's grid grown
    # from depth and on the SLAM map alike.
    result, log = _kitchenette_cup(tmp_path, Strategy.SEMANTIC_FRONTIER, 60.0, on_map,
                                   SearchRevision.SIDES_FIRST)
    assert result.outcome is Outcome.SUCCESS, result.summary_line()
    with LogReader(log) as reader:
        reasons = [c.decision_from_msg(m.message).reason
                   for m in reader.messages(topics=[Topic.DECISION])]
    assert any("approach side:" in r for r in reasons), reasons


def test_on_the_slam_map_the_kitchenette_cup_is_reached_as_soon_as_revision_0_reaches_it(
        tmp_path: Path) -> None:
    # Revision 1 gave up the spots it drove to here (one 0.3 m off, beside the table, that the
    # robot could get no nearer to; 28.8 s); revision 0 reaches the cup in 12 s.
    result, _ = _kitchenette_cup(tmp_path, Strategy.SEMANTIC, 20.0, True, SearchRevision.SIDES_NEAR)
    assert result.outcome is Outcome.SUCCESS, result.summary_line()
    assert result.time_s <= 13.0, result.summary_line()
