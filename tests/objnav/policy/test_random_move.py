"""The decision node's random move: a turn first, then goals drawn from the map's free space,
away from the trail, toward unseen space, never where a goal was given up."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objnav.mapping.grid import FREE, OCCUPIED, UNKNOWN, MapGrid
from objnav.messages import convert as c
from objnav.policy import PolicyConfig, Strategy, make_policy
from objnav.policy.base import SearchRevision
from objnav.policy.errors import PolicyError
from objnav.policy.navigation import Navigator
from objnav.policy.random_move import (
    FULL_TURN,
    MoveKind,
    RandomMoves,
    RandomMoveWeights,
    beside_open_unseen,
    look_sweep,
)
from objnav.semantic.paper import load_model
from tests.objnav.policy.observations import drive, map_grid, observe, room

CONFIG = PolicyConfig(target="cup")


def box(unknown_beyond: float | None = None) -> MapGrid:
    """A 6 m x 4 m room, its corner at (-1, -2)."""
    return map_grid(room(6.0, 4.0, unknown_beyond=unknown_beyond), -1.0, -2.0)


def mover(seed: int) -> tuple[RandomMoves, Navigator]:
    navigator = Navigator(CONFIG)
    return RandomMoves(CONFIG, np.random.default_rng(seed), navigator), navigator


def first_goal(grid: MapGrid, seed: int, trail: list[tuple[float, float]] | None = None
               ) -> tuple[float, float]:
    moves, navigator = mover(seed)
    t = 0.0
    for x, y in trail or [(0.0, 0.0)]:
        o = observe(t, x, y, 0.0, grid=grid)
        navigator.observe(o)
        moves.note_position(o)
        t += 0.1
    velocity, move = moves.act(observe(t, x, y, 0.0, grid=grid))
    assert move is not None and move.kind is MoveKind.LOOK
    assert velocity.linear == 0 and velocity.angular > 0
    yaw = 0.0
    while move is None or move.kind is MoveKind.LOOK:
        t, yaw = t + 0.1, yaw + 0.13
        o = observe(t, x, y, yaw, grid=grid)
        navigator.observe(o)
        _, move = moves.act(o)
    assert move.kind is MoveKind.GOAL and move.goal is not None
    return move.goal


def test_goals_lie_in_the_free_space_and_away_from_where_the_robot_was() -> None:
    grid = box()
    trail = [(x, 0.0) for x in np.arange(-0.5, 4.6, 0.3).tolist()]  # along the middle
    goals = [first_goal(grid, seed, trail) for seed in range(12)]
    for gx, gy in goals:
        row, col = grid.index(np.array([gx]), np.array([gy]))
        assert grid.free_cells[int(row[0]), int(col[0])]
        assert min(math.hypot(gx - tx, gy - ty) for tx, ty in trail) > 1.0
    assert len(set(goals)) > 6  # drawn at random, not chosen


def test_goals_prefer_the_edge_of_what_is_seen() -> None:
    grid = box(unknown_beyond=4.0)  # x > 3 m in the room's frame is unseen
    goals = [first_goal(grid, seed) for seed in range(30)]
    near_unknown = sum(gx > 2.0 - 0.05 for gx, _ in goals)  # within 1 m of x = 3
    assert near_unknown > 0.6 * len(goals)  # a third of the free cells hold most goals


def test_a_goal_given_up_rules_out_its_neighbourhood() -> None:
    grid = box()
    moves, navigator = mover(3)
    t, move = 0.0, None
    while move is None or move.kind is not MoveKind.GOAL:  # the look, then a goal
        o = observe(t, 0.0, 0.0, 0.13 * t * 10, grid=grid)
        navigator.observe(o)
        _, move = moves.act(o)
        t += 0.1
    given_up, chosen_at = move.goal, t
    assert given_up is not None
    while True:  # the robot does not move: after STUCK_NS the goal is given up
        t += 0.1
        o = observe(t, 0.0, 0.0, 0.0, grid=grid)
        navigator.observe(o)
        _, move = moves.act(o)
        if move is not None:
            break
    assert 5.9 < t - chosen_at < 7.0
    assert move.kind is MoveKind.GOAL and move.goal is not None
    assert max(abs(move.goal[0] - given_up[0]), abs(move.goal[1] - given_up[1])) > 1.0


def test_the_semantic_node_moves_randomly_when_nothing_related_is_seen() -> None:
    policy = make_policy(Strategy.SEMANTIC, PolicyConfig(target="cup", model=load_model(
        "paper-office")), np.random.default_rng(5))
    decisions = [d for *_, d in drive(policy, box(), 0.0, 0.0, 0.0, 40.0) if d is not None]
    assert decisions[0].mode is c.DecisionMode.LOOK_AROUND
    assert "looking around first" in decisions[0].reason
    moves = [d for d in decisions if d.mode is c.DecisionMode.RANDOM]
    assert moves and all(d.goal is not None and d.chosen_class == "" for d in moves)
    assert "random move to" in moves[0].reason


def test_it_turns_round_on_arrival_only_where_a_turn_shows_something_new() -> None:
    # A closed room has unknown cells within reach (behind its walls) but no frontier: revision
    # 2 turned round at every goal, revision 3 turns only once at the start there; in a room open
    # at one end both turn on arrival.
    def looks(revision: SearchRevision, grid: MapGrid) -> list[str]:
        policy = make_policy(Strategy.SEMANTIC, PolicyConfig(
            target="cup", model=load_model("paper-office"), search_revision=revision),
            np.random.default_rng(5))
        decisions = [d for *_, d in drive(policy, grid, 0.0, 0.0, 0.0, 40.0) if d is not None]
        assert sum(d.mode is c.DecisionMode.RANDOM for d in decisions) >= 2
        return [d.reason for d in decisions if d.mode is c.DecisionMode.LOOK_AROUND]

    first = "nothing related in view: looking around first"
    assert looks(SearchRevision.GIVEN_UP_KEPT, box()) == [first]
    old = looks(SearchRevision.SIDES_NEAR, box())
    assert old[0] == first and len(old) >= 3 and all("there: looking around" in r for r in old[1:])
    assert len(looks(SearchRevision.GIVEN_UP_KEPT, box(unknown_beyond=4.0))) >= 3


def goals_from_the_origin(grid: MapGrid, config: PolicyConfig, seeds: int,
                          weights: RandomMoveWeights | None = None) -> list[tuple[float, float]]:
    """The first goal drawn after the look round at (0, 0), for each of ``seeds`` seeds."""
    drawn = []
    for seed in range(seeds):
        navigator = Navigator(config)
        moves = RandomMoves(config, np.random.default_rng(seed), navigator, weights)
        yaw, t, move = 0.0, 0.0, None
        while move is None or move.kind is MoveKind.LOOK:
            o = observe(t, 0.0, 0.0, yaw, grid=grid)
            navigator.observe(o)
            moves.note_position(o)
            _, move = moves.act(o)
            t, yaw = t + 0.1, yaw + 0.13
        assert move.kind is MoveKind.GOAL and move.goal is not None
        drawn.append(move.goal)
    return drawn


def test_revision_3_draws_the_new_space_nearer_at_hand() -> None:
    # A hall 12 m long, the robot at its west end: revision 2's draws favoured the cells
    # farthest from the trail, the far end 10 m off; revision 3 counts cells 3 m or more from
    # the trail alike and weighs them down with their travel distance. Still a draw.
    grid = map_grid(room(12.0, 3.0), -1.0, -1.5)

    def goals(revision: SearchRevision) -> list[tuple[float, float]]:
        return goals_from_the_origin(grid, PolicyConfig(target="cup", search_revision=revision),
                                     20)

    old, new = goals(SearchRevision.SIDES_NEAR), goals(SearchRevision.GIVEN_UP_KEPT)
    assert np.mean([x for x, _ in new]) < np.mean([x for x, _ in old]) - 1.5
    assert all(x > 1.0 for x, _ in new) and len(set(new)) > 10  # away from the trail, at random


# --- SearchRevision.VIEW_AWARE ------------------------------------------------------------------------

def sweep(cells: np.ndarray, x: float, y: float, yaw: float, reach: float = 2.5) -> float:
    return look_sweep(map_grid(cells, -1.0, -2.0), x, y, yaw, reach, math.pi / 6)


def test_the_look_sweep_turns_only_toward_the_unseen_the_shorter_way() -> None:
    # A 6 m x 4 m room, its corner at (-1, -2); the robot at (0.5, 0) facing east.
    assert sweep(room(6.0, 4.0), 0.5, 0.0, 0.0) == 0.0  # all seen: no turn
    # Unseen cells (beside free ones) within 2.5 m to the north: a left turn of about 90
    # degrees, not a full one.
    north = room(6.0, 4.0)
    north[round(3.2 / 0.05):round(3.75 / 0.05), round(1.0 / 0.05):round(2.0 / 0.05)] = UNKNOWN
    turn = sweep(north, 0.5, 0.0, 0.0)
    assert 0.5 < turn < 2.0
    # The same facing west: now a right turn.
    assert -2.0 < sweep(north, 0.5, 0.0, math.pi) < -0.5
    # Already in view: nothing to turn for.
    assert sweep(north, 0.5, 0.0, math.pi / 2) == 0.0
    # Unseen all round: (nearly) the full turn, never more.
    open_all = np.full((80, 120), UNKNOWN, dtype=np.int8)
    open_all[30:50, 20:40] = FREE
    assert 5.0 < abs(sweep(open_all, 0.5, 0.0, 0.0)) <= FULL_TURN


def test_the_look_sweep_ignores_the_unseen_behind_walls_and_out_of_sight() -> None:
    # Unknown beyond the room's grown wall (no free cell beside it): no turn.
    closed = room(6.0, 4.0)
    big = np.full((closed.shape[0], closed.shape[1] + 20), UNKNOWN, dtype=np.int8)
    big[:, :closed.shape[1]] = closed
    assert sweep(big, 4.0, 0.0, math.pi) == 0.0
    # Unseen space beside free cells, but behind an inner wall from the robot.
    hidden = room(6.0, 4.0)
    hidden[:, round(3.0 / 0.05):round(3.5 / 0.05)] = OCCUPIED  # a wall across at x = 2..2.5
    hidden[round(1.5 / 0.05):round(2.5 / 0.05), round(4.0 / 0.05):round(4.5 / 0.05)] = UNKNOWN
    assert sweep(hidden, 1.0, 0.0, math.pi) == 0.0
    hidden[:, round(3.0 / 0.05):round(3.5 / 0.05)] = FREE  # the wall gone: it is in sight
    assert sweep(hidden, 1.0, 0.0, math.pi) != 0.0


def arrival_looks(revision: SearchRevision, grid: MapGrid, seed: int = 5) -> list[str]:
    policy = make_policy(Strategy.SEMANTIC, PolicyConfig(
        target="cup", model=load_model("paper-office"), search_revision=revision),
        np.random.default_rng(seed))
    decisions = [d for *_, d in drive(policy, grid, 0.0, 0.0, 0.0, 40.0) if d is not None]
    return [d.reason for d in decisions if d.mode is c.DecisionMode.LOOK_AROUND]


def test_revision_next_turns_at_a_goal_no_farther_than_the_unseen_needs() -> None:
    # A room open to the east: revision 3 makes full turns at the goals it reaches, VIEW_AWARE
    # turns part of the way (toward the open side) or not at all; both start with a full one.
    grid = box(unknown_beyond=4.0)
    first = "nothing related in view: looking around first"
    old = arrival_looks(SearchRevision.GIVEN_UP_KEPT, grid)
    new = arrival_looks(SearchRevision.VIEW_AWARE, grid)
    assert old[0] == first and new[0] == first
    assert all(r == "nothing related in view: there: looking around" for r in old[1:])
    assert len(old) >= 3
    assert all("degrees" in r for r in new[1:])  # partial turns only


# --- RandomMoveWeights.open_min_m2 ---------------------------------------------------------------

def test_a_walled_in_pocket_of_unseen_floor_no_longer_draws_goals() -> None:
    # A hall 10 m long, seen up to x 8 m, with an unseen pocket 0.4 m square at (3, 0) (a
    # table's shadow, walled in by what the map has seen). Every frontier cell counts as next
    # to unseen space by default; with open_min_m2 the pocket's do not, and the draws go to
    # the open end instead. Still a draw.
    cells = room(10.0, 3.0, unknown_beyond=9.0)
    cells[22:30, 72:80] = UNKNOWN  # x 2.6 to 3.0 in the grid's frame, y -0.4 to 0.0
    grid = map_grid(cells, -1.0, -1.5)

    def goals(open_min_m2: float) -> list[tuple[float, float]]:
        return goals_from_the_origin(grid, CONFIG, 24, RandomMoveWeights(open_min_m2=open_min_m2))

    def by_pocket(drawn: list[tuple[float, float]]) -> int:
        return sum(math.hypot(x - 2.8, y + 0.2) <= 1.2 for x, y in drawn)

    every, open_only = goals(0.0), goals(1.0)
    assert by_pocket(every) >= by_pocket(open_only) + 6
    assert sum(x > 6.0 for x, _ in open_only) > sum(x > 6.0 for x, _ in every)
    assert len(set(open_only)) > 10


def test_unseen_cells_count_as_open_only_when_enough_of_them_join() -> None:
    free = np.ones((40, 40), dtype=bool)
    occupied = np.zeros((40, 40), dtype=bool)
    free[:, 35:] = False  # open: 40 x 5 cells of 0.1 m, joined to the unseen beyond the edge
    free[10:13, 10:13] = False  # a pocket of 0.09 m²
    beside = beside_open_unseen(free, occupied, 0.1, 1.0)
    assert beside[:, 34].all() and not beside[1:-1, 33].any()  # the edge's rows border it
    assert not beside[8:15, 8:15].any()
    assert beside_open_unseen(free, occupied, 0.1, 0.05)[9, 11]  # small enough to count
    with pytest.raises(PolicyError, match="open_min_m2"):
        RandomMoveWeights(open_min_m2=-1.0)
