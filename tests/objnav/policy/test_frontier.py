"""Semantic-frontier search: the target first, then the best of related objects and frontiers
(relatedness and travel distance), a look round at the start, random moves with nothing left."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from objnav.mapping.grid import FREE, UNKNOWN, MapGrid
from objnav.messages import convert as c
from objnav.policy import Policy, PolicyConfig, Strategy, make_policy
from objnav.policy.base import Action, SearchRevision
from objnav.policy.errors import PolicyError
from objnav.semantic.paper import load_model
from tests.objnav.policy.observations import ahead, map_grid, observe, room


def frontier_search() -> Policy:
    # paper-office: cup -> book 1.0, potted plant 0.722, mouse 0.096
    return make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
        target="cup", model=load_model("paper-office")), np.random.default_rng(0))


def look_round(policy: Policy, x: float, y: float, **kwargs: Any) -> tuple[list[Action], float]:
    """Steps on the spot while the policy turns round at the start; the actions, the last time."""
    actions, yaw, t = [], 0.0, 0.0
    for _ in range(80):
        action = policy.act(observe(t, x, y, yaw, **kwargs))
        actions.append(action)
        if action.velocity.linear != 0 or (action.decision is not None and action.decision.mode
                                           is not c.DecisionMode.LOOK_AROUND):
            break
        yaw, t = yaw + action.velocity.angular * 0.1, t + 0.1
    return actions, t


def open_room() -> np.ndarray:
    """6 m x 3 m with a doorway at each end leading into unknown space."""
    cells = room(6.0, 3.0)
    cells[25:35, :5] = FREE
    cells[25:35, -5:] = FREE
    return np.pad(cells, ((0, 0), (20, 20)), constant_values=UNKNOWN)  # 1 m beyond each end


def test_the_target_in_view_comes_first() -> None:
    action = frontier_search().act(observe(0, 0, 0, 0, [("book", 2, (1.0, 1.0)),
                                                        ("cup", 7, (2.0, 0.0))]))
    assert action.decision is not None and action.decision.mode is c.DecisionMode.APPROACH_TARGET
    assert action.decision.chosen_class == "cup"


def test_it_looks_round_first_then_heads_for_the_related_object() -> None:
    grid = map_grid(room(6.0, 4.0), -1.0, -2.0)  # closed: no frontier
    policy = frontier_search()
    actions, _ = look_round(policy, 0.0, 0.0, seen=[("book", 2, (3.0, 1.0)), ("mouse", 3, (1.0, 0.0))],
                            grid=grid)
    first = actions[0].decision
    assert first is not None and first.mode is c.DecisionMode.LOOK_AROUND
    assert all(a.velocity.linear == 0 for a in actions[:-1]) and len(actions) > 30  # a full turn
    chosen = actions[-1].decision
    assert chosen is not None and chosen.mode is c.DecisionMode.APPROACH_RELATED
    assert chosen.chosen_class == "book"  # the mouse is nearer but hardly related
    assert [cand.class_name for cand in chosen.candidates] == ["book"]  # mouse under 0.15
    assert chosen.goal is not None and chosen.goal.position[:2] == (3.0, 1.0)


def test_the_nearer_frontier_wins_unless_a_related_object_is_by_the_other() -> None:
    grid = map_grid(open_room(), -1.0, 0.0)  # the room spans x 0 .. 6, doorways at x 0 and 6
    actions, _ = look_round(frontier_search(), 1.5, 1.5, grid=grid)
    chosen = actions[-1].decision
    assert chosen is not None and chosen.mode is c.DecisionMode.EXPLORE_FRONTIER
    assert chosen.goal is not None and chosen.goal.position[0] < 0.5  # the west doorway
    assert len(chosen.candidates) >= 2
    assert all(cand.class_name == "frontier" for cand in chosen.candidates)

    # A potted plant seen at the east doorway: that way promises more than the nearer one.
    actions, _ = look_round(frontier_search(), 1.5, 1.5, grid=grid,
                            seen=[("potted plant", 4, (5.6, 1.5))])
    chosen = actions[-1].decision
    assert chosen is not None and chosen.goal is not None and chosen.goal.position[0] > 5.0
    scores = {cand.class_name: cand.score for cand in chosen.candidates}
    assert set(scores) == {"frontier near potted plant", "potted plant", "frontier"}
    assert min(scores["frontier near potted plant"], scores["potted plant"]) > scores["frontier"]
    assert chosen.chosen_score == max(scores.values())
    assert all(cand.distance > 0 for cand in chosen.candidates)


def test_nothing_left_gives_random_moves() -> None:
    # Revision 3 draws them on the map (objnav.policy.random_move), revision 2 turned and drove.
    grid = map_grid(room(4.0, 4.0), -2.0, -2.0)
    reasons = {}
    for revision in (SearchRevision.SIDES_NEAR, SearchRevision.GIVEN_UP_KEPT):
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="cup", model=load_model("paper-office"), search_revision=revision),
            np.random.default_rng(0))
        actions, _ = look_round(policy, 0.0, 0.0, grid=grid)
        decision = actions[-1].decision
        assert decision is not None and decision.mode is c.DecisionMode.RANDOM
        assert decision.reason.startswith("no frontier or related object left")
        reasons[revision] = decision.reason
    assert "random move (start): turn to" in reasons[SearchRevision.SIDES_NEAR]
    assert "random move to" in reasons[SearchRevision.GIVEN_UP_KEPT]


def test_without_a_map_it_explores_on_the_one_grown_from_depth() -> None:
    # No grid from the brain: a wall 3 m ahead in the depth points, open to either side.
    wall = np.column_stack([np.full(121, 3.0), np.linspace(-0.6, 0.6, 121)])
    policy = frontier_search()
    decision = None
    yaw, t = 0.0, 0.0
    for _ in range(80):
        points = wall if abs(math.remainder(yaw, 2 * math.pi)) < 0.5 else np.zeros((0, 2))
        o = observe(t, 0.0, 0.0, yaw)
        o = type(o)(**{**o.__dict__, "obstacles": points})
        action = policy.act(o)
        if action.decision is not None and action.decision.mode is not c.DecisionMode.LOOK_AROUND:
            decision = action.decision
            break
        yaw, t = yaw + action.velocity.angular * 0.1, t + 0.1
    assert decision is not None and decision.mode is c.DecisionMode.EXPLORE_FRONTIER


def test_the_room_type_near_a_frontier_counts() -> None:
    from objnav.semantic.model import SemanticModel

    # Nothing is related to the teddy bear by the matrix; only the room table tells that clocks
    # stand in bedrooms, where teddy bears are, and ovens in kitchens, where they are not.
    classes = ("clock", "oven", "teddy bear")
    model = SemanticModel("rooms", classes, np.zeros((3, 3)), rooms={
        "bedroom": {"clock": 0.8, "teddy bear": 0.5}, "kitchen": {"oven": 0.9, "clock": 0.1}})
    grid = map_grid(open_room(), -1.0, 0.0)

    def first_choice(seen: str) -> c.Decision:
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="teddy bear", model=model), np.random.default_rng(0))
        actions, _ = look_round(policy, 3.0, 1.5, grid=grid, seen=[(seen, 4, (5.6, 1.5))])
        decision = actions[-1].decision
        assert decision is not None and decision.mode is c.DecisionMode.EXPLORE_FRONTIER
        assert decision.goal is not None
        return decision

    bedroom = first_choice("clock")
    assert bedroom.goal is not None and bedroom.goal.position[0] > 5.0  # the doorway by the clock
    assert "(bedroom?)" in bedroom.chosen_class
    kitchen = first_choice("oven")
    assert kitchen.goal is not None and kitchen.goal.position[0] < 0.5  # the one away from the oven
    assert any("(kitchen?)" in cand.class_name for cand in kitchen.candidates)


def test_a_room_not_yet_told_promises_more_than_one_told_to_be_of_the_wrong_type() -> None:
    from objnav.policy.frontier import FrontierWeights
    from objnav.semantic.model import SemanticModel

    # The nearer doorway opens by an oven (a kitchen: no teddy bears there), the farther one on
    # nothing seen yet. Without the prior both score as rooms of no promise, and the nearer
    # wins; with it, the room not yet told promises the average over the types.
    # A corridor leads to rooms not yet told: it promises as much as they do.
    classes = ("clock", "oven", "teddy bear", "umbrella")
    model = SemanticModel("rooms", classes, np.zeros((4, 4)), rooms={
        "bedroom": {"clock": 0.8, "teddy bear": 0.5}, "kitchen": {"oven": 0.9, "clock": 0.1},
        "corridor": {"umbrella": 0.9}})
    grid = map_grid(open_room(), -1.0, 0.0)

    def first_choice(prior: bool, seen: str = "oven") -> c.Decision:
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="teddy bear", model=model,
            frontier_weights=FrontierWeights(unseen_room_prior=prior)), np.random.default_rng(0))
        actions, _ = look_round(policy, 3.5, 1.5, grid=grid, seen=[(seen, 4, (5.6, 1.5))])
        decision = actions[-1].decision
        assert decision is not None and decision.mode is c.DecisionMode.EXPLORE_FRONTIER
        assert decision.goal is not None
        return decision

    plain = first_choice(False)
    assert plain.goal is not None and plain.goal.position[0] > 5.0  # the kitchen's, nearer
    assert "(kitchen?)" in plain.chosen_class
    told = first_choice(True)
    assert told.goal is not None and told.goal.position[0] < 0.5  # the room not yet told
    unseen = [cand.relatedness for cand in told.candidates if cand.class_name == "frontier"]
    kitchen = [cand.relatedness for cand in told.candidates if "(kitchen?)" in cand.class_name]
    assert unseen and kitchen and min(unseen) > 1.3 * max(kitchen)
    hall = first_choice(True, "umbrella")
    values = {cand.class_name: cand.relatedness for cand in hall.candidates}
    assert values["frontier (corridor?)"] == pytest.approx(values["frontier"], rel=0.05)
    assert hall.goal is not None and hall.goal.position[0] > 5.0  # the nearer, as good


def test_an_object_behind_a_wall_tells_no_room_when_near_is_walked() -> None:
    from objnav.policy.frontier import FrontierWeights
    from objnav.semantic.model import SemanticModel

    # An oven stands in the room beyond the top wall, 2.9 m from the east doorway in a
    # straight line and 4.5 m from it on foot (out of the doorway and round the wall's end).
    # Read in a straight line, it tells the east doorway a kitchen's (no teddy bears there),
    # and the robot takes the west one, farther; walked, neither doorway is told, and the
    # nearer wins.
    classes = ("clock", "oven", "teddy bear")
    model = SemanticModel("rooms", classes, np.zeros((3, 3)), rooms={
        "bedroom": {"clock": 0.8, "teddy bear": 0.5}, "kitchen": {"oven": 0.9, "clock": 0.1}})
    cells = np.pad(open_room(), ((0, 30), (0, 0)), constant_values=UNKNOWN)  # 1.5 m beyond
    grid = map_grid(cells, -1.0, 0.0)
    oven = (4.0, 3.6)

    def first_choice(by_walk: bool) -> c.Decision:
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="teddy bear", model=model,
            frontier_weights=FrontierWeights(near_by_walk=by_walk)), np.random.default_rng(0))
        actions, _ = look_round(policy, 3.5, 1.5, grid=grid, seen=[("oven", 4, oven)])
        decision = actions[-1].decision
        assert decision is not None and decision.mode is c.DecisionMode.EXPLORE_FRONTIER
        assert decision.goal is not None
        return decision

    straight = first_choice(False)
    assert straight.goal is not None and straight.goal.position[0] < 0.5
    assert any("(kitchen?)" in cand.class_name for cand in straight.candidates)
    walked = first_choice(True)
    assert walked.goal is not None and walked.goal.position[0] > 5.0
    assert not any("(" in cand.class_name for cand in walked.candidates)


def test_a_related_object_counts_by_how_likely_the_target_is_in_its_room() -> None:
    from objnav.policy.frontier import FrontierWeights
    from objnav.semantic.model import SemanticModel

    # A book is as related to the cup in the bedroom (by the bed, the nearer one) as in the
    # kitchen (by the oven); the room table says cups are in kitchens, never in bedrooms.
    classes = ("bed", "book", "cup", "oven")
    related = np.zeros((4, 4))
    related[1, 2] = related[2, 1] = 1.0
    model = SemanticModel("rooms", classes, related, rooms={
        "bedroom": {"bed": 0.9, "book": 0.5}, "kitchen": {"oven": 0.9, "book": 0.5, "cup": 0.4}})
    grid = map_grid(open_room(), -1.0, 0.0)
    seen = [("book", 4, (1.0, 1.0)), ("bed", 5, (1.0, 2.2)),
            ("book", 6, (5.2, 1.0)), ("oven", 7, (5.2, 2.2))]

    def first_choice(weight: float) -> c.Decision:
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="cup", model=model, frontier_weights=FrontierWeights(object_room_weight=weight)),
            np.random.default_rng(0))
        actions, _ = look_round(policy, 2.0, 1.5, grid=grid, seen=seen)
        decision = actions[-1].decision
        assert decision is not None and decision.goal is not None
        return decision

    plain = first_choice(0.0)  # the room plays no part: the nearer book
    assert plain.chosen_class == "book" and plain.goal is not None
    assert plain.goal.position[0] < 2.0
    roomed = first_choice(1.0)  # the bedroom's book is worth next to nothing
    assert roomed.goal is not None and roomed.goal.position[0] > 3.0
    books = {round(cand.position[0], 1): cand.score for cand in roomed.candidates
             if cand.class_name == "book"}
    assert books[5.2] > 0.3 and books[1.0] < books[5.2] / 10
    with pytest.raises(PolicyError, match="object_room_weight must be at most 1"):
        FrontierWeights(object_room_weight=1.5)


def test_a_related_object_seen_from_near_counts_as_looked_at() -> None:
    from objnav.policy.frontier import FrontierWeights

    # Two books in a closed room: one 1.5 m from where the robot looks round, one 3.5 m.
    grid = map_grid(room(6.0, 4.0), -1.0, -2.0)
    seen = [("book", 2, (1.5, 0.0)), ("book", 3, (3.5, 1.0))]

    def books(looked_from_m: float) -> dict[int, float]:
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="cup", model=load_model("paper-office"),
            frontier_weights=FrontierWeights(looked_from_m=looked_from_m)),
            np.random.default_rng(0))
        actions, _ = look_round(policy, 0.0, 0.0, grid=grid, seen=seen)
        decision = actions[-1].decision
        assert decision is not None
        return {cand.instance_id: cand.score for cand in decision.candidates
                if cand.class_name == "book"}

    assert set(books(0.0)) == {2, 3}  # off: every related object not reached is a goal
    assert set(books(2.0)) == {3}  # the near one was in view from 1.5 m: nothing new beside it
    assert books(2.0)[3] == books(0.0)[3]
    assert books(4.0) == {}
    with pytest.raises(PolicyError, match="looked_from_m"):
        FrontierWeights(looked_from_m=-1.0)


def test_the_last_resort_is_the_nearest_frontier_not_a_random_move() -> None:
    # A closed room but for a gap 0.2 m wide in its west wall onto unknown space: a frontier
    # too small to be a candidate (and too narrow to plan through).
    cells = room(4.0, 4.0)
    cells[38:42, :5] = FREE
    grid = map_grid(np.pad(cells, ((0, 0), (10, 0)), constant_values=UNKNOWN), -2.5, -2.0)
    model = load_model("paper-office")
    decisions = {}
    for revision in SearchRevision:
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="cup", model=model, search_revision=revision), np.random.default_rng(0))
        actions, _ = look_round(policy, 0.5, 0.0, grid=grid)
        decisions[revision] = actions[-1].decision
    first = decisions[SearchRevision.ORIGINAL]
    assert first is not None and first.mode is c.DecisionMode.RANDOM  # as it was
    last = decisions[SearchRevision.SIDES_FIRST]
    assert last is not None and last.mode is c.DecisionMode.EXPLORE_FRONTIER
    assert "nearest frontier" in last.reason
    assert last.goal is not None and last.goal.position[0] < -1.7  # the gap, x -2.0 .. -1.75


def test_the_last_resort_takes_the_frontiers_given_up_fewest_times_first() -> None:
    # Three gaps too narrow to be candidates, east (1.5 m from the robot), north (2.0 m) and
    # west (2.5 m); the robot cannot move, so each is given up after STUCK_NS. Revision 2 goes
    # back to the nearer two once their minute is over; revision 3 keeps count and takes them
    # in turn.
    cells = room(4.0, 4.0)
    cells[38:42, :5] = FREE
    cells[38:42, -5:] = FREE
    cells[-5:, 38:42] = FREE
    grid = map_grid(np.pad(cells, ((0, 10), (10, 10)), constant_values=UNKNOWN), -2.5, -2.0)
    model = load_model("paper-office")
    chosen: dict[SearchRevision, list[tuple[int, int]]] = {}
    for revision in (SearchRevision.SIDES_NEAR, SearchRevision.GIVEN_UP_KEPT):
        policy = make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
            target="cup", model=model, search_revision=revision), np.random.default_rng(0))
        actions, t = look_round(policy, 0.5, 0.0, grid=grid)
        decisions = [actions[-1].decision]
        while t < 80.0:
            t += 0.1
            decisions.append(policy.act(observe(t, 0.5, 0.0, 0.0, grid=grid)).decision)
        chosen[revision] = [(round(d.goal.position[0]), round(d.goal.position[1]))
                            for d in decisions if d is not None and d.goal is not None
                            and "nearest frontier" in d.reason]
    east, north, west = (2, 0), (0, 2), (-2, 0)
    old, new = chosen[SearchRevision.SIDES_NEAR], chosen[SearchRevision.GIVEN_UP_KEPT]
    assert len(old) == len(new) == 13  # one every STUCK_NS and a step
    assert old.count(west) == 1 and old.count(east) == 6  # as it was
    assert [new.count(gap) for gap in (east, north, west)] == [5, 4, 4]
    assert new[:6] == [east, north, west] * 2


def frontier_search_at(revision: SearchRevision) -> Policy:
    return make_policy(Strategy.SEMANTIC_FRONTIER, PolicyConfig(
        target="cup", model=load_model("paper-office"), search_revision=revision),
        np.random.default_rng(0))


def test_a_gap_with_little_unseen_behind_it_no_longer_draws_the_robot() -> None:
    # open_room with a patch 0.6 m x 0.3 m against its south wall never seen (under a chair),
    # 0.9 m from the robot; the doorways are 2.8 m and 3.2 m away.
    cells = open_room()
    cells[5:11, 70:82] = UNKNOWN
    grid = map_grid(cells, -1.0, 0.0)
    goals = {}
    for revision in (SearchRevision.GIVEN_UP_KEPT, SearchRevision.VIEW_AWARE):
        actions, _ = look_round(frontier_search_at(revision), 2.8, 1.5, grid=grid)
        chosen = actions[-1].decision
        assert chosen is not None and chosen.mode is c.DecisionMode.EXPLORE_FRONTIER
        assert chosen.goal is not None
        goals[revision] = chosen.goal.position[:2]
    assert goals[SearchRevision.GIVEN_UP_KEPT][1] < 1.0  # the gap, as it was
    assert goals[SearchRevision.VIEW_AWARE][0] < 0.5  # the nearer doorway


def test_a_frontier_seen_from_near_that_stays_is_given_up() -> None:
    # The map does not change: the west doorway, 1.2 m away and in view, stays a frontier. From
    # revision VIEW_AWARE on it is given up as seen after SEEN_NS; before, only for no progress
    # (STUCK_NS) while the robot stands.
    grid = map_grid(open_room(), -1.0, 0.0)
    reasons: dict[SearchRevision, list[str]] = {}
    for revision in (SearchRevision.GIVEN_UP_KEPT, SearchRevision.VIEW_AWARE):
        policy = frontier_search_at(revision)
        actions, t = look_round(policy, 1.2, 1.5, grid=grid)
        first = actions[-1].decision
        assert first is not None and first.goal is not None and first.goal.position[0] < 0.5
        reasons[revision] = []
        for step in range(30):  # 3 s facing the doorway, standing
            action = policy.act(observe(t + 0.1 * (step + 1), 1.2, 1.5, math.pi, grid=grid))
            if action.decision is not None:
                reasons[revision].append(action.decision.reason)
    assert reasons[SearchRevision.GIVEN_UP_KEPT] == []
    new = reasons[SearchRevision.VIEW_AWARE]
    assert new and new[0].endswith("seen and still a frontier: choosing again")


def test_a_frontier_in_reach_and_sight_is_turned_to_before_driving() -> None:
    # The west doorway 1.2 m behind the robot, in a straight line of sight: from revision VIEW_AWARE
    # on the robot turns to it on the spot; before, it drove along the path (steering round).
    grid = map_grid(open_room(), -1.0, 0.0)
    velocities = {}
    for revision in (SearchRevision.GIVEN_UP_KEPT, SearchRevision.VIEW_AWARE):
        policy = frontier_search_at(revision)
        _, t = look_round(policy, 1.2, 1.5, grid=grid)
        velocities[revision] = policy.act(observe(t + 0.1, 1.2, 1.5, 0.0, grid=grid)).velocity
    turn = velocities[SearchRevision.VIEW_AWARE]
    assert turn.linear == 0.0 and abs(turn.angular) == pytest.approx(1.82 * 0.7)
    assert velocities[SearchRevision.GIVEN_UP_KEPT] != turn
    # Once it has been in view, the drive along the path is not turned away from again.
    policy = frontier_search_at(SearchRevision.VIEW_AWARE)
    _, t = look_round(policy, 1.2, 1.5, grid=grid)
    policy.act(observe(t + 0.1, 1.2, 1.5, math.pi, grid=grid))
    after = policy.act(observe(t + 0.2, 1.2, 1.5, 0.0, grid=grid)).velocity
    assert after == velocities[SearchRevision.GIVEN_UP_KEPT]


def test_the_weights_are_episode_settings_that_reach_the_policy() -> None:
    import json

    from objnav.episode import EpisodeConfig, episode_brain, model_bytes
    from objnav.policy.errors import PolicyError
    from objnav.policy.frontier import FrontierWeights, SemanticFrontierSearch
    from replay.errors import ReplayError
    from replay.settings import apply_setting

    config = apply_setting(EpisodeConfig(strategy=Strategy.SEMANTIC_FRONTIER),
                           "frontier.room_weight", "1.5")
    assert config.frontier == FrontierWeights(room_weight=1.5)
    assert EpisodeConfig.from_json(config.to_json()) == config
    policy = episode_brain(config, {1: "cup"}, model_bytes(config)).policy
    assert isinstance(policy, SemanticFrontierSearch) and policy.weights.room_weight == 1.5
    # A log recorded before the weights were settings scored with the defaults of then, the
    # objects' room weight not yet there (0); one recorded before that weight, likewise.
    values = json.loads(config.to_json())
    del values["frontier"]
    assert EpisodeConfig.from_json(json.dumps(values)).frontier == FrontierWeights(
        room_weight=0.5, object_room_weight=0.0, unseen_room_prior=False)
    values = json.loads(config.to_json())
    del values["frontier"]["object_room_weight"]
    assert EpisodeConfig.from_json(json.dumps(values)).frontier == FrontierWeights(
        room_weight=1.5, object_room_weight=0.0)
    assert FrontierWeights().object_room_weight == 0.0  # a setting, off by default
    assert FrontierWeights().unseen_room_prior and FrontierWeights().room_weight == 1.0
    values = json.loads(config.to_json())
    del values["frontier"]["looked_from_m"]
    assert EpisodeConfig.from_json(json.dumps(values)).frontier.looked_from_m == 0.0
    values = json.loads(apply_setting(config, "frontier.unseen_room_prior", "true").to_json())
    assert EpisodeConfig.from_json(json.dumps(values)).frontier.unseen_room_prior is True
    del values["frontier"]["unseen_room_prior"]
    assert EpisodeConfig.from_json(json.dumps(values)).frontier.unseen_room_prior is False
    values = json.loads(apply_setting(config, "frontier.near_by_walk", "true").to_json())
    assert EpisodeConfig.from_json(json.dumps(values)).frontier.near_by_walk is True
    del values["frontier"]["near_by_walk"]  # recorded before the setting: straight lines
    assert EpisodeConfig.from_json(json.dumps(values)).frontier.near_by_walk is False
    with pytest.raises(PolicyError, match="distance_scale_m"):
        FrontierWeights(distance_scale_m=0.0)
    with pytest.raises(ReplayError, match=r"frontier\.room_weight=-1"):
        apply_setting(config, "frontier.room_weight", "-1")


def test_a_frontier_receding_before_the_robot_driving_at_speed_is_not_given_up() -> None:
    # A corridor whose far end the map shows only 2.2 m ahead of the robot, which drives down it
    # at full speed: the frontier goal recedes 0.26 m every second and the straight distance to
    # it never shrinks. VIEW_AWARE gave it up for no progress after STUCK_NS; from PROGRESS_AWARE on the
    # receding goal is progress.
    from objnav.policy.frontier import STUCK_NS

    def corridor(x: float) -> MapGrid:
        return map_grid(room(14.0, 1.5, unknown_beyond=x + 1.0 + 2.2), -1.0, 0.0)

    reasons: dict[SearchRevision, list[str]] = {}
    for revision in (SearchRevision.VIEW_AWARE, SearchRevision.PROGRESS_AWARE):
        policy = frontier_search_at(revision)
        actions, t = look_round(policy, 0.0, 0.75, grid=corridor(0.0))
        first = actions[-1].decision
        assert first is not None and first.goal is not None and first.goal.position[0] > 1.5
        reasons[revision] = []
        x = 0.0
        for step in range(round(2.5 * STUCK_NS / 1e8)):
            x = 0.026 * step
            grid = corridor(x)
            action = policy.act(observe(t + 0.1 * (step + 1), x, 0.75, 0.0, grid=grid,
                                        front=ahead(grid, x, 0.75, 0.0)))
            if action.decision is not None:
                reasons[revision].append(action.decision.reason)
    assert any(r.endswith("no progress: choosing again") for r in reasons[SearchRevision.VIEW_AWARE])
    assert not any("no progress" in r for r in reasons[SearchRevision.PROGRESS_AWARE])


def test_a_frontier_that_moves_while_the_robot_stands_is_still_no_progress() -> None:
    # The corridor's far end flickers between 2.2 m and 2.7 m ahead of a robot that does not
    # move (held by what the map does not show): the goal moves, but that is no progress.
    def corridor(reach: float) -> MapGrid:
        return map_grid(room(14.0, 1.5, unknown_beyond=1.0 + reach), -1.0, 0.0)

    policy = frontier_search_at(SearchRevision.PROGRESS_AWARE)
    _, t = look_round(policy, 0.0, 0.75, grid=corridor(2.2))
    reasons = []
    for step in range(100):
        grid = corridor(2.2 if (step // 10) % 2 == 0 else 2.7)
        action = policy.act(observe(t + 0.1 * (step + 1), 0.0, 0.75, 0.0, grid=grid))
        if action.decision is not None:
            reasons.append(action.decision.reason)
    assert any(r.endswith("no progress: choosing again") for r in reasons)


def test_from_next_on_a_frontier_behind_the_robot_costs_more_than_one_ahead() -> None:
    # open_room from its middle: the doorways at either end are as far by travel. VIEW_AWARE
    # takes the same one whichever way the robot faces; from PROGRESS_AWARE on, the one ahead.
    from objnav.policy.frontier import SemanticFrontierSearch

    grid = map_grid(open_room(), -1.0, 0.0)
    chosen: dict[tuple[SearchRevision, float], tuple[float, float]] = {}
    for revision in (SearchRevision.VIEW_AWARE, SearchRevision.PROGRESS_AWARE):
        for yaw in (0.0, math.pi):
            policy = frontier_search_at(revision)
            assert isinstance(policy, SemanticFrontierSearch)
            candidates = policy.candidates(observe(0.0, 3.0, 1.5, yaw, grid=grid), grid)
            frontiers = [(score, goal.x) for score, goal, _ in candidates]
            east = max(frontiers, key=lambda f: f[1])
            west = min(frontiers, key=lambda f: f[1])
            chosen[revision, yaw] = (east[0], west[0])
    old_east, old_west = chosen[SearchRevision.VIEW_AWARE, 0.0]
    assert chosen[SearchRevision.VIEW_AWARE, math.pi] == (old_east, old_west)
    east_facing = chosen[SearchRevision.PROGRESS_AWARE, 0.0]
    west_facing = chosen[SearchRevision.PROGRESS_AWARE, math.pi]
    assert east_facing[0] > east_facing[1] and west_facing[1] > west_facing[0]
    # Behind costs the travel of a half turn: 0.45 m at 1.82 rad/s and 0.26 m/s.
    half_turn = math.exp(-math.pi / 1.82 * 0.26 / 4.0)
    assert east_facing[1] / east_facing[0] == pytest.approx(half_turn, rel=0.05)
