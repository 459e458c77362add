"""SearchRevision.PROGRESS_AWARE's driving: a search turn held the way it started, turns to and fro on the
spot backed off from within seconds, and the place the robot was blocked at weighed on the plans."""

from __future__ import annotations

import itertools
import math

import numpy as np

from objnav.mapping.grid import OCCUPIED
from objnav.messages import convert as c
from objnav.policy.base import Observation, PolicyConfig, SearchRevision
from objnav.policy.navigation import (
    BUMP_MARGIN_M,
    SEARCH_TURN_RAD,
    TO_AND_FRO_NS,
    BumpedGrid,
    Navigator,
    contact,
)
from tests.objnav.policy.observations import K, map_grid, room


def _facing_a_wall(t: float, yaw: float, depth: float = 0.25,
                   free_at: float | None = None) -> Observation:
    """The robot at the origin at time t, everything across the view ``depth`` m off (a wall),
    but for the heading ``free_at`` (rad), 3 m free."""
    profile = tuple((h, 3.0 if free_at is not None and abs(h - free_at) < 0.01 else depth)
                    for h in np.linspace(-0.5, 0.5, 11).tolist())
    stamp = round(t * 1e9)
    return Observation(stamp, c.Odometry(stamp, c.Pose.from_xy_yaw(0.0, 0.0, yaw)), (), stamp,
                       depth, K, (), profile)


def _turns(revision: SearchRevision, steps: int) -> list[c.Velocity]:
    """The commands steering at a waypoint 2 m off whose bearing flips sign at every step, as it
    did when the robot turned past it (0.11 rad per step at 1.09 rad/s) with a wall ahead."""
    navigator = Navigator(PolicyConfig(target="cup", search_revision=revision))
    commands = []
    for k in range(steps):
        bearing = 0.05 if k % 2 == 0 else -0.05
        observation = _facing_a_wall(k * 0.1, 0.0)
        commands.append(navigator.unstick(observation, navigator.steer(bearing, 2.0, observation)))
    return commands


def test_with_no_heading_free_the_turn_keeps_the_way_it_started() -> None:
    turns = [v.angular for v in _turns(SearchRevision.PROGRESS_AWARE, 14)]
    assert all(t > 0 for t in turns)  # started to the left with the bearing, kept on
    old = [v.angular for v in _turns(SearchRevision.VIEW_AWARE, 14)]
    assert sum(1 for a, b in itertools.pairwise(old) if a * b < 0) == len(old) - 1


def test_a_search_turn_that_finds_nothing_free_in_a_quarter_turn_backs_off() -> None:
    commands = _turns(SearchRevision.PROGRESS_AWARE, 40)
    first = next(k for k, v in enumerate(commands) if v.linear < 0)
    turned = sum(abs(v.angular) * 0.1 for v in commands[1:first])
    assert SEARCH_TURN_RAD - 0.15 <= turned <= SEARCH_TURN_RAD + 0.15
    assert all(v.linear < 0 and v.angular > 0 for v in commands[first:first + 10])  # on round
    assert all(v.linear >= 0 for v in _turns(SearchRevision.VIEW_AWARE, 40))


def test_the_search_turn_goes_on_past_the_goal_until_the_goal_is_in_view_and_free() -> None:
    navigator = Navigator(PolicyConfig(target="cup"))

    def turn(t: float, bearing: float, free_at: float | None = None) -> float:
        return navigator.steer(bearing, 2.0, _facing_a_wall(t, 0.0, free_at=free_at)).angular

    assert turn(0.0, -0.05) < 0  # to the right, where the goal is
    # Turned right past it: the goal 1.2 rad to the left, out of view, nothing free.
    assert turn(0.1, 1.2) < 0  # on round the same way (revision 4 turned back at once)
    assert turn(0.2, 1.2, free_at=0.3) > 0  # through a heading that frees up
    assert turn(0.3, 1.2) < 0  # none again: still the search's way
    assert turn(0.4, 0.2, free_at=0.2) > 0  # the goal in view and free: done searching
    assert turn(0.5, 1.2) > 0  # out of view again, no search under way: by the bearing


def test_a_search_turn_is_not_held_across_a_gap() -> None:
    navigator = Navigator(PolicyConfig(target="cup"))
    assert navigator.steer(0.05, 2.0, _facing_a_wall(0.0, 0.0)).angular > 0
    # Seconds later (other commands in between): started afresh by the goal's bearing.
    assert navigator.steer(-0.05, 2.0, _facing_a_wall(3.0, 0.0)).angular < 0


def _to_and_fro(revision: SearchRevision, seconds: float) -> float | None:
    """When (s) the navigator backs off from turns in place that change sides at every step,
    the robot not moving; None if it does not within ``seconds``."""
    navigator = Navigator(PolicyConfig(target="cup", search_revision=revision))
    for k in range(round(seconds / 0.1)):
        command = c.Velocity(0.0, 1.09 if k % 2 else -1.09)
        velocity = navigator.unstick(_facing_a_wall(k * 0.1, 0.0), command)
        if velocity.linear < 0:
            return k * 0.1
    return None


def test_turns_to_and_fro_without_moving_are_backed_off_within_seconds() -> None:
    at = _to_and_fro(SearchRevision.PROGRESS_AWARE, 5.0)
    assert at is not None and at <= TO_AND_FRO_NS / 1e9
    assert _to_and_fro(SearchRevision.VIEW_AWARE, 5.0) is None  # waited for WEDGED_NS (10 s)


def test_a_look_round_in_place_is_not_backed_off() -> None:
    navigator = Navigator(PolicyConfig(target="cup"))
    for k in range(60):  # 6 s turning one way
        velocity = navigator.unstick(_facing_a_wall(k * 0.1, 0.0), c.Velocity(0.0, 1.27))
        assert velocity.linear == 0.0


def _pressed_against_a_chair() -> tuple[Navigator, c.Velocity, Observation]:
    """The robot at (2, 2) heading east, a grown chair's edge at its left (y from 2.05), what is
    ahead free; commanded forward for 2.5 s without moving."""
    cells = room(4.0, 4.0)
    cells[41:52, 30:42] = OCCUPIED  # y 2.05-2.6, x 1.5-2.1: beside the robot's left front
    grid = map_grid(cells, 0.0, 0.0)
    navigator = Navigator(PolicyConfig(target="cup"))
    velocity = c.Velocity()
    observation = _at(0.0, grid)
    for k in range(26):
        observation = _at(k * 0.1, grid)
        navigator.observe(observation)
        velocity = navigator.unstick(observation, c.Velocity(0.26, 0.0))
        if velocity.linear < 0:
            break
    return navigator, velocity, observation


def _at(t: float, grid: object) -> Observation:
    stamp = round(t * 1e9)
    profile = tuple((h, 3.0) for h in np.linspace(-0.5, 0.5, 11).tolist())
    return Observation(stamp, c.Odometry(stamp, c.Pose.from_xy_yaw(2.0, 2.0, 0.0)), (), stamp,
                       3.0, K, (), profile, grid=grid)  # type: ignore[arg-type]


def test_blocked_beside_an_obstacle_backs_off_away_from_it_and_marks_it() -> None:
    navigator, velocity, observation = _pressed_against_a_chair()
    assert velocity.linear < 0 and velocity.angular < 0  # backing, nose away from the left
    later = navigator.unstick(_at(observation.stamp_ns / 1e9 + 0.5, navigator.grid),
                              c.Velocity(0.26, 0.0))
    assert later.linear < 0 and later.angular < 0  # the same turn to the end of the back-off
    assert len(navigator.bumps) == 1
    bump = navigator.bumps[0]
    assert bump.y > 2.1 and abs(math.hypot(bump.x - 2.0, bump.y - 2.0) - 0.2) < 0.01
    navigator.observe(_at(observation.stamp_ns / 1e9 + 0.1, navigator.grid))
    planned = navigator.planner.grid
    assert isinstance(planned, BumpedGrid)
    assert navigator.grid is not planned  # the strategies' grid stays the map's
    rows, cols = planned.index(np.array([0.0, 4.0]), np.array([0.0, 4.0]))
    window = (int(rows[0]), int(rows[1]), int(cols[0]), int(cols[1]))
    added = planned.occupied(window) & ~navigator.grid.occupied(window)
    rows, cols = np.nonzero(added)
    xs, ys = (cols + 0.5) * 0.05, (rows + 0.5) * 0.05  # the window's corner is at (0, 0)
    assert added.any()
    assert np.all(np.hypot(xs - bump.x, ys - bump.y) <= 0.18 + BUMP_MARGIN_M)
    # Gone once its time is up.
    navigator.observe(_at(observation.stamp_ns / 1e9 + 31.0, navigator.grid))
    assert not navigator.bumps and navigator.planner.grid is navigator.grid


def test_the_contact_side_is_not_guessed_without_an_obstacle_near() -> None:
    grid = map_grid(room(4.0, 4.0), 0.0, 0.0)
    assert contact(grid, 2.0, 2.0, 0.0, 0.18) is None
    cells = room(4.0, 4.0)
    cells[30:35, 44:47] = OCCUPIED  # behind the robot's back (x 2.2-2.35 when it faces west)
    assert contact(map_grid(cells, 0.0, 0.0), 2.0, 1.6, math.pi, 0.18) is None
    ahead = contact(map_grid(cells, 0.0, 0.0), 2.0, 1.6, 0.0, 0.18)  # facing east: ahead-left
    assert ahead is not None and ahead[0] > 2.0


def test_before_next_blocked_back_offs_mark_nothing_and_alternate() -> None:
    cells = room(4.0, 4.0)
    cells[41:52, 30:42] = OCCUPIED
    grid = map_grid(cells, 0.0, 0.0)
    navigator = Navigator(PolicyConfig(target="cup", search_revision=SearchRevision.VIEW_AWARE))
    turns = []
    for k in range(30):
        observation = _at(k * 0.1, grid)
        navigator.observe(observation)
        velocity = navigator.unstick(observation, c.Velocity(0.26, 0.0))
        if velocity.linear < 0:
            turns.append(velocity.angular)
    assert not navigator.bumps and navigator.planner.grid is grid
    assert turns[0] < 0 and all(t > 0 for t in turns[1:])  # revision 4's turns, as logged


def test_the_turns_steered_while_backing_off_count_for_no_search() -> None:
    navigator = Navigator(PolicyConfig(target="cup"))
    commands = []
    for k in range(40):  # backed off from turns to and fro, then steered at a wall
        observation = _facing_a_wall(k * 0.1, 0.0)
        steered = navigator.steer(0.05, 2.0, observation)
        command = steered if k >= 5 else c.Velocity(0.0, 1.09 if k % 2 else -1.09)
        commands.append(navigator.unstick(observation, command))
    backing = [k for k, v in enumerate(commands) if v.linear < 0]
    assert backing[0] <= 5
    end = next(k for k in range(backing[0], 40) if commands[k].linear >= 0)
    # The search starts after the back-off: a quarter turn (15 steps) before the next one.
    assert all(v.linear >= 0 for v in commands[end:end + 14])
