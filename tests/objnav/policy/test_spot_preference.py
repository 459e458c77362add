"""The last metre from SearchRevision.VIEW_AWARE: approach spots near the target, with room round them,
cost less than the far ones squeezed against a table's corner or a chair's (objnav.policy.approach
.Preference); older revisions choose as before."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from objnav.mapping.grid import OCCUPIED, MapGrid
from objnav.messages import convert as c
from objnav.planning import FastMarchingPlanner
from objnav.policy.approach import ROOM_M, STAND_M, Preference, Spot, approach_spots
from objnav.policy.base import PolicyConfig, SearchRevision
from objnav.policy.memory import ObjectMemory
from objnav.policy.navigation import CLEARANCE_M, Navigator, TargetRule, clear_waypoint
from tests.objnav.policy.observations import RESOLUTION, map_grid, observe, room

# A 6 m x 6 m room; a table x 2.0-3.2, y 2.6-3.4 and a chair x 2.2-2.65, y 1.95-2.4 drawn up
# to its south side, both grown by the robot's radius; the cup 0.3 m from the table's east and
# south edges, as the apartment's dining-table cup stands.
CUP = (2.9, 2.9)
SOUTH_WEST = (1.0, 1.5)


def cells() -> np.ndarray:
    grid = room(6.0, 6.0)

    def paint(x0: float, x1: float, y0: float, y1: float) -> None:
        grid[round(y0 / RESOLUTION):round(y1 / RESOLUTION),
             round(x0 / RESOLUTION):round(x1 / RESOLUTION)] = OCCUPIED

    paint(1.82, 3.38, 2.42, 3.58)  # the table
    paint(2.02, 2.83, 1.77, 2.58)  # the chair
    return grid


def room_at(spot: Spot) -> float:
    """How far the spot's cell is from the nearest grown obstacle (m)."""
    occupied = cells() == OCCUPIED
    distance = ndimage.distance_transform_edt(~occupied) * RESOLUTION
    return float(distance[int(spot.y / RESOLUTION), int(spot.x / RESOLUTION)])


def apart(spot: Spot | tuple[float, float]) -> float:
    x, y = (spot.x, spot.y) if isinstance(spot, Spot) else spot
    return math.hypot(x - CUP[0], y - CUP[1])


def test_a_near_spot_with_room_round_it_wins_over_the_far_one_beside_the_chair() -> None:
    grid = map_grid(cells(), 0.0, 0.0)
    old = approach_spots(grid, SOUTH_WEST, CUP, [], 0.18, CLEARANCE_M)[0]
    new = approach_spots(grid, SOUTH_WEST, CUP, [], 0.18, CLEARANCE_M, Preference())[0]
    # Before: the cheapest by travel, 0.88 m off and pressed against the chair's grown corner.
    assert apart(old) > 0.85 and room_at(old) < 0.1
    # Now: east of the chair, under the table's south edge, 0.2 m nearer and with room round it.
    assert apart(new) <= STAND_M + 0.15
    assert room_at(new) >= ROOM_M - RESOLUTION


def test_the_preference_charges_distance_beyond_the_stand_and_want_of_room_only() -> None:
    grid = map_grid(cells(), 0.0, 0.0)
    plain = {(s.x, s.y): s.cost for s in approach_spots(grid, SOUTH_WEST, CUP, [], 0.18,
                                                         CLEARANCE_M)}
    prefer = Preference()
    charged = approach_spots(grid, SOUTH_WEST, CUP, [], 0.18, CLEARANCE_M, prefer)
    assert {(s.x, s.y) for s in charged} == set(plain)  # the same candidates
    for s in charged:
        extra = s.cost - plain[(s.x, s.y)]
        lower = prefer.near_weight * max(0.0, apart(s) - prefer.stand_m)
        assert extra >= lower - 1e-9
        if room_at(s) >= prefer.room_m:
            assert extra == pytest.approx(lower)
        else:
            assert extra > lower


def chosen(revision: SearchRevision) -> tuple[float, float]:
    """The approach side the target rule picks first from SOUTH_WEST, the cup in view."""
    grid = map_grid(cells(), 0.0, 0.0)
    config = PolicyConfig(target="cup", search_revision=revision)
    navigator = Navigator(config)
    rule = TargetRule(config, navigator)
    memory = ObjectMemory()
    yaw = math.atan2(CUP[1] - SOUTH_WEST[1], CUP[0] - SOUTH_WEST[0])
    o = observe(0.0, *SOUTH_WEST, yaw, [("cup", 7, CUP)], grid=grid, depth=2.0)
    navigator.observe(o)
    memory.remember(o)
    step = rule.act(o, memory)
    assert step is not None and step.note is not None
    x, y = step.note.split(": ")[1].split(" (")[0].split(", ")
    return float(x), float(y)


def test_older_revisions_choose_the_side_they_chose_before() -> None:
    grid = map_grid(cells(), 0.0, 0.0)
    old = approach_spots(grid, SOUTH_WEST, CUP, [], 0.18, CLEARANCE_M)[0]
    new = approach_spots(grid, SOUTH_WEST, CUP, [], 0.18, CLEARANCE_M, Preference())[0]
    for revision in (SearchRevision.SIDES_FIRST, SearchRevision.SIDES_NEAR,
                     SearchRevision.GIVEN_UP_KEPT):
        assert chosen(revision) == pytest.approx((old.x, old.y), abs=0.006)
    assert (old.x, old.y) == pytest.approx((2.875, 2.025))  # as revision 3 chose it
    assert chosen(SearchRevision.VIEW_AWARE) == pytest.approx((new.x, new.y), abs=0.006)


def segment_crosses(grid: MapGrid, a: tuple[float, float], b: tuple[float, float]) -> bool:
    for k in range(4, 101):  # the robot's own cell aside
        x, y = a[0] + (b[0] - a[0]) * k / 100, a[1] + (b[1] - a[1]) * k / 100
        row, col = grid.index(np.array([x]), np.array([y]))
        if grid.occupied_cells[int(row[0]), int(col[0])]:
            return True
    return False


def test_round_a_corner_beside_the_robot_the_waypoint_keeps_clear_of_it() -> None:
    # The robot south of the chair's corner, the spot north-east of it beyond the corner: the
    # planner's waypoint (nearest the goal within 0.5 m) lies round the corner, the line to it
    # through the chair's grown corner; the waypoint kept clear is on the path, short of it.
    grid = map_grid(cells(), 0.0, 0.0)
    start, spot = (2.65, 1.55), (3.05, 2.25)
    plan = FastMarchingPlanner(grid, 0.2, clearance_m=0.6).plan(start, spot, 0.1)
    assert plan.waypoint is not None and segment_crosses(grid, start, plan.waypoint)
    kept = clear_waypoint(grid, start, plan.path, plan.waypoint, 0.5)
    assert kept in plan.path and not segment_crosses(grid, start, kept)
    assert math.dist(start, kept) >= 0.15  # it still leads on
    # A line that crosses nothing keeps the planner's waypoint.
    assert clear_waypoint(grid, (4.5, 1.0), ((4.5, 1.0), (4.5, 1.2)), (4.5, 1.4), 0.5) == (4.5, 1.4)


@pytest.mark.parametrize("revision", [SearchRevision.GIVEN_UP_KEPT, SearchRevision.VIEW_AWARE])
def test_the_drive_to_the_spot_keeps_clear_from_the_next_revision_only(
        revision: SearchRevision) -> None:
    grid = map_grid(cells(), 0.0, 0.0)
    config = PolicyConfig(target="cup", search_revision=revision)
    navigator = Navigator(config)
    rule = TargetRule(config, navigator)
    memory = ObjectMemory()
    start = (2.65, 1.55)
    o = observe(0.0, *start, math.pi / 4, [("cup", 7, CUP)], grid=grid, depth=1.5)
    navigator.observe(o)
    memory.remember(o)
    assert rule.act(o, memory) is not None
    spot = rule._spots.spot if rule._spots is not None else None
    assert spot is not None
    plan = navigator.planner.plan(start, (spot.x, spot.y), 0.1)
    assert plan.waypoint is not None
    expected = (plan.waypoint if revision < SearchRevision.VIEW_AWARE else
                clear_waypoint(grid, start, plan.path, plan.waypoint, 0.5))
    assert navigator._waypoint == expected
    if revision >= SearchRevision.VIEW_AWARE:
        assert not segment_crosses(grid, start, expected)


def glance(revision: SearchRevision) -> tuple[Spot, list[c.Velocity]]:
    """The cup seen from the south-east, 1.6 m off (the spot chosen), then the robot, facing
    east, 0.78 m from it with the cup (north-west of it) out of view: the spot, and the
    commands after the first."""
    grid = map_grid(cells(), 0.0, 0.0)
    config = PolicyConfig(target="cup", search_revision=revision)
    navigator = Navigator(config)
    rule = TargetRule(config, navigator)
    memory = ObjectMemory()
    commands = []
    for k in range(6):
        o = (observe(0.0, 4.2, 1.6, 2.1, [("cup", 7, CUP)], grid=grid, depth=1.5) if k == 0 else
             observe(k / 10, 3.45, 2.35, 0.0, grid=grid))
        navigator.observe(o)
        memory.remember(o)
        step = rule.act(o, memory)
        assert step is not None
        commands.append(step.velocity)
    assert rule._spots is not None and rule._spots.spot is not None
    return rule._spots.spot, commands[1:]


def test_near_enough_to_the_target_on_the_way_the_robot_turns_to_look_at_it() -> None:
    spot, commands = glance(SearchRevision.VIEW_AWARE)
    assert math.dist((spot.x, spot.y), (3.45, 2.35)) > 0.2  # not at the spot
    # Turning left, in place, to the cup; revision 3 turns right, to its spot's waypoint.
    assert all(v.linear == 0.0 and v.angular > 0 for v in commands)
    _, old = glance(SearchRevision.GIVEN_UP_KEPT)
    assert all(v.angular < 0 for v in old)
