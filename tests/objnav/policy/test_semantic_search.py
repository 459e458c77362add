"""The decision node: most related object first, turn around on arrival, switch to better."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from objnav.episode import EpisodeConfig
from objnav.mapping.grid import UNKNOWN, MapGrid
from objnav.messages import convert as c
from objnav.policy import PolicyConfig, Strategy, make_policy
from objnav.policy.base import Observation, Policy, SearchRevision
from objnav.policy.navigation import wrap
from objnav.semantic.paper import load_model
from objnav.world.camera import CameraConfig
from recorders.logwriter import LogWriter
from recorders.sim.episode import Outcome, run_episode
from replay.engine import replay_log
from replay.reader import LogReader
from replay.verify import verify
from tests.objnav.policy.observations import map_grid, room
from tests.objnav.policy.observations import observe as observed
from tests.recorders.sim.scenes import KITCHENETTE, write

K = c.Intrinsics.from_horizontal_fov(64, 48, math.pi / 3)


def observe(t: float, x: float, y: float, yaw: float,
            seen: list[tuple[str, int, tuple[float, float]]]) -> Observation:
    detections = tuple(c.Detection(name, 1.0, (0.0, 0.0, 4.0, 4.0), str(i), (0.0, 0.0, 2.0), 50)
                       for name, i, _ in seen)
    return Observation(int(t * 1e9), c.Odometry(int(t * 1e9), c.Pose.from_xy_yaw(x, y, yaw)),
                       detections, int(t * 1e9), math.inf, K,
                       tuple(where for _, _, where in seen))


def policy(target: str = "cup", revision: SearchRevision = SearchRevision.VIEW_AWARE) -> Policy:
    """The decision node; before SearchRevision.PROGRESS_AWARE it chooses from its first step on."""
    return make_policy(Strategy.SEMANTIC, PolicyConfig(
        target=target, model=load_model("paper-office"), search_revision=revision),
        np.random.default_rng(0))


def test_heads_for_the_most_related_object() -> None:
    p = policy()
    # paper-office: cup -> book 1.0, potted plant 0.722, mouse 0.096
    action = p.act(observe(0, 0, 0, 0, [("mouse", 1, (2.0, 0.0)), ("book", 2, (2.0, 2.0)),
                                        ("potted plant", 3, (3.0, -1.0))]))
    assert action.decision is not None
    assert action.decision.mode is c.DecisionMode.APPROACH_RELATED
    assert action.decision.chosen_class == "book"
    assert [cand.class_name for cand in action.decision.candidates][:2] == ["book", "potted plant"]
    assert action.decision.goal is not None and action.decision.goal.position[:2] == (2.0, 2.0)
    assert action.velocity.angular > 0  # the book is to the left


def test_arrival_turns_around_then_moves_on() -> None:
    p = policy()
    p.act(observe(0, 0, 0, 0, [("book", 2, (1.0, 0.0)), ("potted plant", 3, (4.0, 0.0))]))
    arrived = p.act(observe(1, 0.5, 0, 0, []))
    assert arrived.decision is not None and arrived.decision.mode is c.DecisionMode.LOOK_AROUND
    assert arrived.velocity.linear == 0 and arrived.velocity.angular != 0
    yaw, t, action = 0.0, 1.0, arrived
    while (action is arrived or action.decision is None) and t < 20:
        assert action.velocity.linear == 0  # turning on the spot until the look ends
        t += 0.1
        yaw += 0.12
        action = p.act(observe(t, 0.5, 0, yaw, []))
    assert action.decision is not None and action.decision.chosen_class == "potted plant"


def test_switches_when_a_much_better_object_appears() -> None:
    p = policy()
    first = p.act(observe(0, 0, 0, 0, [("mouse", 1, (3.0, 0.0))]))
    # mouse: 0.096, not worth a detour: nothing related, so the random moves start (with a turn)
    assert first.decision is not None
    assert first.decision.mode in (c.DecisionMode.RANDOM, c.DecisionMode.LOOK_AROUND)
    assert first.decision.chosen_class == ""
    second = p.act(observe(0.1, 0, 0, 0, [("chair", 4, (3.0, 0.0))]))
    assert second.decision is not None and second.decision.chosen_class == "chair"
    third = p.act(observe(0.2, 0.1, 0, 0, [("book", 5, (3.0, 1.0))]))
    assert third.decision is not None and third.decision.chosen_class == "book"
    assert "switch to book" in third.decision.reason


def test_target_in_view_wins() -> None:
    p = policy()
    action = p.act(observe(0, 0, 0, 0, [("book", 2, (2.0, 2.0)), ("cup", 7, (3.0, 0.0))]))
    assert action.decision is not None and action.decision.mode is c.DecisionMode.APPROACH_TARGET
    assert action.decision.chosen_class == "cup"


def test_objects_beside_one_reached_count_as_visited_with_it() -> None:
    # The potted plant stands 0.8 m from the book: the turn at the book shows it as well.
    chosen = {}
    for revision in SearchRevision:
        p = make_policy(Strategy.SEMANTIC, PolicyConfig(
            target="cup", model=load_model("paper-office"), search_revision=revision),
            np.random.default_rng(0))
        p.act(observe(0, 0, 0, 0, [("book", 2, (1.0, 0.0)), ("potted plant", 3, (1.3, 0.8))]))
        yaw, t, goals = 0.0, 1.0, []
        while t < 9:  # arrived at the book: a full turn (5 s), then the next choice
            action = p.act(observe(t, 0.5, 0, yaw, []))
            if action.decision is not None:
                goals.append(action.decision.chosen_class)
            t, yaw = t + 0.1, yaw + 0.12
        chosen[revision] = goals
    assert "potted plant" in chosen[SearchRevision.ORIGINAL]
    assert chosen[SearchRevision.SIDES_FIRST] and "potted plant" not in chosen[SearchRevision.SIDES_FIRST]


def decisions_at_a_book(revision: SearchRevision, grid: MapGrid | None,
                        seconds: float = 9.0) -> list[c.Decision]:
    """The semantic node sees a book 1 m ahead, reaches it at 0.5 m and turns where told."""
    p = make_policy(Strategy.SEMANTIC, PolicyConfig(
        target="cup", model=load_model("paper-office"), search_revision=revision),
        np.random.default_rng(0))
    first = p.act(observed(0, 0, 0, 0, [("book", 2, (1.0, 0.0))], grid=grid))
    decisions = [first.decision] if first.decision else []
    yaw, t = 0.0, 1.0
    while t < seconds:
        action = p.act(observed(t, 0.5, 0, yaw, grid=grid))
        if action.decision is not None:
            decisions.append(action.decision)
        t, yaw = t + 0.1, yaw + 0.12 * (1 if action.velocity.angular >= 0 else -1)
    return decisions


def test_revision_next_makes_no_second_turn_for_the_random_moves() -> None:
    # Revision 3 turned round at the book, then round again as its random moves' first step.
    old = decisions_at_a_book(SearchRevision.GIVEN_UP_KEPT, None)
    new = decisions_at_a_book(SearchRevision.VIEW_AWARE, None)
    assert [d.mode for d in old[1:3]] == [c.DecisionMode.LOOK_AROUND] * 2
    assert "looking around first" in old[2].reason
    assert new[1].mode is c.DecisionMode.LOOK_AROUND and "at book" in new[1].reason
    assert not any("looking around first" in d.reason for d in new)
    assert new[2].mode is c.DecisionMode.RANDOM


def test_revision_next_turns_at_an_object_only_where_something_is_unseen() -> None:
    # The room round the book is all on the map: revision 3 turns round for better candidates,
    # VIEW_AWARE goes on to its next choice at once (a random move: nothing else is related).
    room_seen = map_grid(room(6.0, 4.0), -1.0, -2.0)
    old = decisions_at_a_book(SearchRevision.GIVEN_UP_KEPT, room_seen)
    new = decisions_at_a_book(SearchRevision.VIEW_AWARE, room_seen)
    assert old[1].mode is c.DecisionMode.LOOK_AROUND
    assert old[1].reason == "at book: turning around for better candidates"
    assert new[1].mode is c.DecisionMode.APPROACH_RELATED
    assert new[1].reason == "at book: all in view range seen, choosing again"
    assert new[1].stamp_ns == old[1].stamp_ns
    assert new[2].mode is c.DecisionMode.RANDOM and new[2].stamp_ns == new[1].stamp_ns + 100_000_000
    # Unseen space to the north of the book: a part turn, the shorter way (left).
    open_north = room(6.0, 4.0)
    open_north[round(3.2 / 0.05):round(3.75 / 0.05), round(1.0 / 0.05):round(2.0 / 0.05)] = UNKNOWN
    part = decisions_at_a_book(SearchRevision.VIEW_AWARE, map_grid(open_north, -1.0, -2.0))
    assert part[1].mode is c.DecisionMode.LOOK_AROUND and "degrees left" in part[1].reason


def test_revision_next_reaches_the_kitchenette_cup_and_replays(tmp_path: Path) -> None:
    # A whole episode on the SLAM map with VIEW_AWARE's turns: the cup is still reached, and the log
    # replays to the same bytes.
    scene = write(tmp_path, KITCHENETTE)
    log = tmp_path / "episode.mcap"
    with LogWriter(log) as writer:
        result = run_episode(EpisodeConfig(
            scene=str(scene), strategy=Strategy.SEMANTIC, target="cup", seed=2, max_time_s=30.0,
            min_start_distance_m=1.5, camera=CameraConfig(width=128, height=96),
            search_revision=SearchRevision.VIEW_AWARE), writer)
    assert result.outcome is Outcome.SUCCESS, result.summary_line()
    with LogReader(log) as reader:
        report = verify(reader, replay_log(reader))
    assert report.identical, report.first


def start_decisions(revision: SearchRevision, grid: MapGrid | None = None
                    ) -> list[c.Decision]:
    """The start of an episode: a potted plant (0.722 to the cup) ahead in the first frame; the
    book (1.0) behind the robot comes into view while it turns, the plant out of it."""
    p = policy(revision=revision)
    decisions, yaw, t = [], 0.0, 0.0
    while t < 8.0:
        behind = abs(wrap(yaw - math.pi)) < math.pi / 6
        seen = [("book", 2, (-1.5, 0.0))] if behind else []
        if abs(wrap(yaw)) < math.pi / 6:
            seen.append(("potted plant", 3, (1.5, 0.0)))
        action = p.act(observed(t, 0.0, 0.0, yaw, seen, grid=grid))
        if action.decision is not None:
            decisions.append(action.decision)
        if action.velocity.linear > 0:
            break  # on its way to its choice
        t, yaw = t + 0.1, wrap(yaw + action.velocity.angular * 0.1)
    return decisions


def test_revision_next_finishes_the_start_look_before_choosing() -> None:
    # VIEW_AWARE heads for the plant in the first frame and never turns round to the book;
    # PROGRESS_AWARE makes the whole first turn, then heads for the most related of all it saw.
    old = start_decisions(SearchRevision.VIEW_AWARE)
    new = start_decisions(SearchRevision.PROGRESS_AWARE)
    assert old[0].mode is c.DecisionMode.APPROACH_RELATED
    assert old[0].chosen_class == "potted plant"
    assert not any(d.chosen_class == "book" for d in old)
    assert new[0].mode is c.DecisionMode.LOOK_AROUND and new[0].reason == "looking around first"
    chosen = [d for d in new if d.mode is c.DecisionMode.APPROACH_RELATED]
    assert chosen and chosen[0].chosen_class == "book"
    assert chosen[0].stamp_ns >= 4_000_000_000  # after the turn (FULL_TURN at 1.27 rad/s)
    assert "potted plant" in [cand.class_name for cand in chosen[0].candidates]


def test_revision_next_still_takes_the_target_during_the_look() -> None:
    p = policy(revision=SearchRevision.PROGRESS_AWARE)
    first = p.act(observed(0, 0, 0, 0, [("book", 2, (1.5, 0.0))]))
    assert first.decision is not None and first.decision.mode is c.DecisionMode.LOOK_AROUND
    action = p.act(observed(0.1, 0, 0, 0.12, [("cup", 7, (2.0, 0.5))]))
    assert action.decision is not None
    assert action.decision.mode is c.DecisionMode.APPROACH_TARGET


def test_the_decision_nodes_weights_are_episode_settings_that_reach_the_policy() -> None:
    import json

    from objnav.episode import episode_brain, model_bytes
    from objnav.policy.random_move import RandomMoveWeights
    from objnav.policy.semantic_search import SemanticSearch, SemanticWeights
    from replay.errors import ReplayError
    from replay.settings import apply_setting

    config = apply_setting(EpisodeConfig(strategy=Strategy.SEMANTIC),
                           "semantic.random_move.open_min_m2", "1")
    config = apply_setting(config, "semantic.min_relatedness", "0.2")
    assert config.semantic == SemanticWeights(min_relatedness=0.2,
                                              random_move=RandomMoveWeights(open_min_m2=1.0))
    assert EpisodeConfig.from_json(config.to_json()) == config
    policy = episode_brain(config, {1: "cup"}, model_bytes(config)).policy
    assert isinstance(policy, SemanticSearch)
    assert policy.weights.min_relatedness == 0.2
    assert policy.weights.random_move.open_min_m2 == 1.0
    # A log recorded before the weights were settings ran the defaults.
    values = json.loads(config.to_json())
    del values["semantic"]
    assert EpisodeConfig.from_json(json.dumps(values)).semantic == SemanticWeights()
    with pytest.raises(ReplayError, match=r"semantic\.distance_scale_m=0"):
        apply_setting(config, "semantic.distance_scale_m", "0")
