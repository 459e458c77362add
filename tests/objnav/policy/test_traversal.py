"""Traversal Search: walls followed on the right, corners turned, free-standing obstacles left,
the target approached once seen."""

from __future__ import annotations

import math

import numpy as np

from objnav.mapping.grid import FREE, OCCUPIED
from objnav.messages import convert as c
from objnav.policy import Policy, PolicyConfig, Strategy, make_policy
from objnav.policy.traversal import WALL_M, follow_heading, wall_field
from tests.objnav.policy.observations import drive, map_grid, observe, room


def traversal() -> Policy:
    return make_policy(Strategy.TRAVERSAL, PolicyConfig(target="cup"), np.random.default_rng(0))


def test_the_wall_is_followed_on_the_right_at_its_distance() -> None:
    grid = map_grid(room(6.0, 3.0), 0.0, 0.0)  # grown walls 0.25 m thick round a 6 m x 3 m room
    reading = wall_field(grid, 2.0, 0.25 + WALL_M, 0.18)
    assert math.isclose(reading.distance, WALL_M, abs_tol=0.05)
    assert reading.gy > 0.99  # away from the south wall
    assert abs(follow_heading(reading.distance, reading.gx, reading.gy)) < 0.05  # east
    # Too far off: steer toward the wall; too close: away from it.
    far = wall_field(grid, 2.0, 0.25 + WALL_M + 0.2, 0.18)
    near = wall_field(grid, 2.0, 0.25 + WALL_M - 0.1, 0.18)
    assert follow_heading(far.distance, far.gx, far.gy) < -0.2
    assert follow_heading(near.distance, near.gx, near.gy) > 0.2

    steps = drive(traversal(), grid, 1.0, 0.9, 0.0, 30.0)
    first = next(d for *_, d in steps if d is not None)
    assert first.mode is c.DecisionMode.FOLLOW_WALL and "following it on the right" in first.reason
    xs = [x for x, *_ in steps]
    assert max(xs) - xs[0] > 3.0  # along the south wall, east
    # Round the south-east corner (turned left), north along the east wall, then west.
    x, y, yaw, _ = steps[250]
    assert math.isclose(x, 6.0 - 0.25 - WALL_M, abs_tol=0.08)
    assert y > 1.0 and abs(math.remainder(yaw - math.pi / 2, 2 * math.pi)) < 0.2
    x, y, yaw, _ = steps[-1]
    assert math.isclose(y, 3.0 - 0.25 - WALL_M, abs_tol=0.08)
    assert abs(math.remainder(yaw - math.pi, 2 * math.pi)) < 0.2
    assert all(min(x, y, 6.0 - x, 3.0 - y) > 0.25 + 0.05 for x, y, *_ in steps)  # no contact


def test_the_followed_jamb_keeps_the_robot_going_through_the_door() -> None:
    cells = room(6.0, 3.0)
    cells[-5:, 280 // 5 * 0 + 50:68] = FREE  # a 0.9 m door in the north wall, x 2.5 .. 3.4
    grid = map_grid(np.pad(cells, ((0, 40), (0, 0)), constant_values=FREE), 0.0, 0.0)
    # Beside the door's west jamb, the east jamb nearer: following the west one, the reading
    # stays on it.
    point = (2.5 + 0.05, 2.75 + 0.05)
    nearest = wall_field(grid, *point, 0.18)
    followed = wall_field(grid, *point, 0.18, follow=(2.45, 2.8))
    assert followed.wall is not None and followed.wall[0] < 2.5
    assert nearest.wall is not None


def test_a_free_standing_obstacle_is_left_after_one_circuit() -> None:
    cells = np.full((200, 200), FREE, dtype=np.int8)  # 10 m x 10 m open floor
    cells[90:110, 90:110] = OCCUPIED  # a 1 m x 1 m table (grown) in the middle
    grid = map_grid(cells, 0.0, 0.0)
    steps = drive(traversal(), grid, 4.5 - WALL_M, 5.0, math.pi / 2, 80.0)
    reasons = [d.reason for *_, d in steps if d is not None]
    assert any("free-standing obstacle: leaving it" in r for r in reasons), reasons
    left = next(i for i, (*_, d) in enumerate(steps) if d is not None and "leaving" in d.reason)
    assert max(math.hypot(x - 5.0, y - 5.0) for x, y, *_ in steps[left:]) > 2.0


def test_the_target_in_view_is_approached() -> None:
    policy = traversal()
    action = policy.act(observe(0, 0, 0, 0, [("cup", 7, (2.0, 1.0))]))
    assert action.decision is not None and action.decision.mode is c.DecisionMode.APPROACH_TARGET
    assert action.decision.chosen_class == "cup" and action.decision.chosen_instance == 7
    assert action.decision.goal is not None and action.decision.goal.position[:2] == (2.0, 1.0)
    assert action.velocity.angular > 0  # it is to the left


def test_with_nothing_near_it_drives_on_to_a_wall() -> None:
    cells = np.full((200, 200), FREE, dtype=np.int8)
    action = traversal().act(observe(0, 5.0, 5.0, 0.3, grid=map_grid(cells, 0.0, 0.0)))
    assert action.decision is not None and "no wall within" in action.decision.reason
    assert action.velocity.linear > 0 and action.velocity.angular == 0
