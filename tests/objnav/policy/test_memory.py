"""The policies' bookkeeping of goals given up: for a while once, for good when given up again."""

from __future__ import annotations

import math

from objnav.policy.memory import GivenUp, ObjectMemory
from tests.objnav.policy.observations import observe

S = 1_000_000_000


def test_a_place_given_up_once_is_ruled_out_for_a_while() -> None:
    given_up = GivenUp(radius_m=0.8, hold_ns=60 * S, for_good=2)
    given_up.add(10 * S, 1.0, 2.0)
    assert given_up.ruled_out(20 * S, 1.3, 2.2)  # within the radius, within the hold
    assert not given_up.ruled_out(20 * S, 2.0, 2.0)  # 1 m away
    assert not given_up.ruled_out(71 * S, 1.0, 2.0)  # the hold is over: the map may have changed
    assert given_up.times(1.0, 2.0) == 1


def test_a_place_given_up_twice_is_ruled_out_for_good() -> None:
    given_up = GivenUp(radius_m=0.8, hold_ns=60 * S, for_good=2)
    given_up.add(10 * S, 1.0, 2.0)
    given_up.add(30 * S, 1.4, 2.0)  # the same frontier, moved a little as the map grew
    assert given_up.ruled_out(500 * S, 1.2, 2.0)
    assert not given_up.ruled_out(500 * S, 3.0, 2.0)
    assert given_up.times(1.2, 2.0) == 2


def test_without_for_good_nothing_is_ruled_out_for_good() -> None:
    # As before SearchRevision.GIVEN_UP_KEPT: a minute, however often it was given up.
    given_up = GivenUp(radius_m=0.8, hold_ns=60 * S)
    for when in (10, 20, 30):
        given_up.add(when * S, 1.0, 2.0)
    assert given_up.ruled_out(80 * S, 1.0, 2.0)
    assert not given_up.ruled_out(91 * S, 1.0, 2.0)


def test_an_object_remembers_where_the_robot_stood_at_its_nearest_detection() -> None:
    memory = ObjectMemory()
    memory.remember(observe(0, 0.0, 0.0, 0.0, [("book", 2, (3.0, 0.0))]))
    memory.remember(observe(1, 1.0, 1.0, 0.0, [("book", 2, (3.0, 0.0))]))  # nearer
    memory.remember(observe(2, -2.0, 0.0, 0.0, [("book", 2, (3.0, 0.0))]))  # farther
    [book] = memory.objects
    assert book.seen_from == (1.0, 1.0)
    assert book.nearest_seen_m == math.hypot(2.0, 1.0)
