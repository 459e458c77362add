"""Getting to the target: the other side of a desk when the near end leaves no room."""

from __future__ import annotations

import math

from objnav.mapping.grid import OCCUPIED
from objnav.policy.navigation import side_spot
from tests.objnav.policy.observations import map_grid, room


def test_the_side_spot_is_near_the_target_reachable_and_untried() -> None:
    cells = room(6.0, 6.0)  # corner at (0, 0)
    cells[40:80, 20:36] = OCCUPIED  # a desk (grown) from x 1.0 to 1.8, y 2.0 to 4.0
    grid = map_grid(cells, 0.0, 0.0)
    target = (1.4, 3.0)  # on the desk
    start = (1.4, 1.2)  # below its near end
    spot = side_spot(grid, start, target, [start], 0.18)
    assert spot is not None
    x, y = spot
    assert 0.4 <= math.hypot(x - target[0], y - target[1]) <= 0.9
    assert x < 1.0 or x > 1.8  # beside the desk, not on it
    assert math.hypot(x - start[0], y - start[1]) > 0.4
    again = side_spot(grid, start, target, [start, spot], 0.18)
    assert again is not None and math.hypot(again[0] - x, again[1] - y) > 0.4  # not the same
    walled = room(6.0, 6.0)
    walled[:, 50:56] = OCCUPIED  # a wall between the robot and the target
    assert side_spot(map_grid(walled, 0.0, 0.0), (1.0, 3.0), (4.0, 3.0), [], 0.18) is None
