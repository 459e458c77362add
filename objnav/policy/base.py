"""What every search strategy sees and does at each control step."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

from objnav.messages.convert import Decision, Detection, Intrinsics, Odometry, Velocity
from objnav.planning.grid import PlanningGrid
from objnav.semantic.model import SemanticModel

if TYPE_CHECKING:
    from objnav.policy.frontier import FrontierWeights
    from objnav.policy.semantic_search import SemanticWeights


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """What the oracle knows, in the scene's frame: where the map frame's origin (the robot's
    start pose) is, where the robot's centre can be, and the targets' footprints."""

    start: tuple[float, float, float]  # x, y, yaw
    free: npt.NDArray[np.bool_]  # [row = y, col = x]
    origin: tuple[float, float]  # the corner of cell (0, 0)
    resolution: float
    targets: tuple[tuple[float, float, float, float, float], ...]  # centre x, y, size x, y, yaw
    success_radius_m: float
    # Cells under walls and furniture, on the same grid as ``free`` (what depth points hit).
    obstacles: npt.NDArray[np.bool_] | None = None
    # The cells under walls alone (the same grid): a wall never holds the target up.
    walls: npt.NDArray[np.bool_] | None = None

    def to_map(self, x: float, y: float) -> tuple[float, float]:
        sx, sy, yaw = self.start
        dx, dy = x - sx, y - sy
        return (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy)

    def from_map(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        sx, sy, start_yaw = self.start
        cos, sin = math.cos(start_yaw), math.sin(start_yaw)
        return (sx + cos * x - sin * y, sy + sin * x + cos * y,
                math.remainder(start_yaw + yaw, 2 * math.pi))


class SearchRevision(IntEnum):
    """How the strategies search and approach, by revision: a log records the one it ran with
    (its configuration lacking it: ORIGINAL), so that it replays as it was."""

    ORIGINAL = 0
    # The last metre chosen on the map before the first try (a free cell 0.4-0.9 m from the
    # target with a line of sight to it, objnav.policy.approach), creeps that end on no
    # progress; the decision node's bookkeeping without wasted turns and detours; frontier
    # search's last resort the nearest frontier, its weights tuned.
    SIDES_FIRST = 1
    # SIDES_FIRST with the last metre mended for the SLAM map (objnav.policy.navigation): a
    # spot the robot cannot get nearer to (what is ahead at the stop distance) counts as reached
    # within SPOT_NEAR_M, where revision 1 turned at one 0.3 m off for 6 s and gave it up; there
    # the target in view is crept at straight by its bearing in the image; a drive to a spot
    # ends after PATH_STALL_NS without progress in a straight line or along the path.
    SIDES_NEAR = 2
    # SIDES_NEAR with the bookkeeping of given-up goals kept (objnav.policy.memory.GivenUp): a
    # place given up twice (a frontier or a random move's goal: no progress, no path, reached
    # and still unseen past) is ruled out for the rest of the episode, not for a minute; the
    # frontier search's last resort never takes a frontier ruled out while another is left, and
    # takes the nearest by travel on the map. The random move weighs up cells near the map's
    # frontier (free cells beside unseen ones), not near any unknown cell (those behind every
    # wall), and nearer ones (3 m from the trail counts as new, travel discounts), and turns
    # round on arrival only where a frontier lies within reach; semantic-frontier with no
    # frontier left makes those random moves, not turn-and-drive ones. The oracle's line of sight
    # is blocked by every wall, and a drive to its goal zone that gains nothing for 10 s gives
    # the zone up (objnav.policy.oracle).
    GIVEN_UP_KEPT = 3
    # GIVEN_UP_KEPT with the robot using what its camera can see. The last metre mended for
    # the SLAM map's error (objnav.policy.approach.Preference, navigation.SpotApproach): a spot
    # pays 4 m of travel per metre beyond 0.6 m from the target and 6 m per metre within 0.2 m
    # of a grown obstacle (the 0.9 m spots at a table's corner or beside a chair held the robot
    # 1.05 m from the cup and were given up one after another); the drive to it steers at the
    # farthest point of the path within the lookahead that a straight line reaches clear of
    # obstacles (it cut round a chair's corner below the camera's view); within
    # arrive_distance_m of the target with a line of sight on the map the robot counts as there
    # and turns to look. The decision node's turns cut to what they can show
    # (random_move.look_sweep): a turn on arrival goes the shorter way and only as far as brings
    # into view the unknown cells beside the map's free space in reach (3.5 m at a related
    # object, 2.5 m at a random goal) and in line of sight, none where there are none; after a
    # turn at a related object the random moves start without their own. Semantic-frontier's
    # frontiers are marked down when they open onto less than 1 m^2 of unseen floor (within
    # 2.5 m, joined to them: gaps behind table legs and chairs); a frontier goal within 2.5 m
    # and in line of sight is turned to until first in view; one in view for 1.5 s in all from
    # within 1.5 m that is still a frontier is given up as seen (frontier, exploration).
    VIEW_AWARE = 4
    # VIEW_AWARE with the robot knowing when it makes progress. Semantic-frontier's give-ups
    # mended for frontiers that move: no progress is measured along the planned path too, and a
    # frontier that recedes before the robot (the map grows as it drives) counts as progress
    # (frontier.RECEDED_M); its candidates pay for the turn to face them (up to 0.45 m of travel
    # for a goal behind). The decision node finishes a look-around before it chooses a related
    # object (the start's turn always), so that it chooses among all the turn shows. The driving
    # unsticks itself (objnav.policy.navigation): a search turn with no heading free is held the way
    # it started and backed off from after a quarter turn, turns to and fro on the spot are
    # backed off from within 2 s, and a place the robot was blocked at weighs on the plans for
    # 30 s.
    PROGRESS_AWARE = 5


LATEST_SEARCH = SearchRevision.PROGRESS_AWARE
# What a new recording runs unless told (--set search_revision=N). SIDES_FIRST stayed opt-in:
# on the SLAM map it gave up approach spots it was driving to (a kitchenette cup, 0.6 m away,
# not reached in 25 s that ORIGINAL reaches in 12 s). SIDES_NEAR, measured against ORIGINAL on
# the map (apartment, one trial per target; the kitchenette, three), took no episode more than
# 0.2 s longer and reached one revision 0 did not (README, "Search strategies and the paper's
# Table 2").
# GIVEN_UP_KEPT, against SIDES_NEAR on the last protocol's seeds (apartment; the README,
# "Search revision 3"): semantic found the two teddy bears SIDES_NEAR never saw in 300 s (trials
# 0-5: 6/6 in 1055 s against 4/6 in 1381 s), semantic-frontier's slow starts took up to 111 s
# less and its others the same; semantic's other targets (trials 0-2, other random draws) took
# 140 s more in all.
# VIEW_AWARE, against GIVEN_UP_KEPT on the same starts: the cup's first sighting to success
# 25.9 -> 16.9 s (semantic-frontier, seeds 0-3) and 27.1 -> 12.6 s (semantic); semantic's
# keyboard seeds 0-2 84.7 -> 55.5 s, teddy bear 0-5 1055 -> 906 s in all; semantic-frontier on
# tuning scenes (generated:3 from seed 4000) 11/12, SPL 0.543 -> 12/12, 0.600.
# PROGRESS_AWARE, against VIEW_AWARE on the Table 2 protocol (apartment, trials 10, 160 episodes):
# semantic SPL 0.464 -> 0.500 (40/40), semantic-frontier 0.555 -> 0.618 (40/40), semantic's time
# over traversal's 0.67 -> 0.59 on average (keyboard 1.04 -> 0.73).
DEFAULT_SEARCH = SearchRevision.PROGRESS_AWARE


@dataclass
class DecisionCount:
    """The sequence numbers of a strategy's decisions: 0, 1, 2, ... in the order they are made."""

    made: int = 0

    def take(self) -> int:
        """The next decision's number."""
        number = self.made
        self.made += 1
        return number


@dataclass(frozen=True)
class PolicyConfig:
    target: str
    # The semantic association model (strategies that use a prior); None for the others.
    model: SemanticModel | None = None
    # Full knowledge of the scene, for the oracle only.
    ground_truth: GroundTruth | None = None
    max_linear_mps: float = 0.26
    max_angular_rps: float = 1.82
    robot_radius_m: float = 0.18
    # Closer than this to what is ahead, the robot does not drive forward.
    stop_distance_m: float = 0.45
    # The target counts as reached when it is in view and this close (depth).
    arrive_distance_m: float = 0.8
    search_revision: SearchRevision = LATEST_SEARCH
    # semantic-frontier's scoring (None: objnav.policy.frontier.FrontierWeights' defaults).
    frontier_weights: FrontierWeights | None = None
    # The decision node's (semantic's; None: objnav.policy.semantic_search.SemanticWeights').
    semantic_weights: SemanticWeights | None = None


@dataclass(frozen=True)
class Observation:
    stamp_ns: int
    odom: Odometry
    detections: tuple[Detection, ...]  # from the latest camera frame
    frame_stamp_ns: int | None
    front_clearance_m: float  # free depth straight ahead, inf when nothing is seen
    intrinsics: Intrinsics | None
    # Where each detection is on the floor plane, in the odometry frame (None without depth).
    positions: tuple[tuple[float, float] | None, ...] = ()
    # (heading, free distance) across the view: where the robot could drive (see the brain).
    clearance_profile: tuple[tuple[float, float], ...] = ()
    # Depth points in the robot's height band from a frame new at this step, (N, 2) in the
    # odometry frame; None when no new frame arrived since the last step.
    obstacles: npt.NDArray[np.float64] | None = None
    # The map's passable grid (the mapping node's), when the brain maps; planners prefer it.
    grid: PlanningGrid | None = None


@dataclass(frozen=True)
class Action:
    velocity: Velocity
    decision: Decision | None = None
    # A new path (x, y in the pose's frame) when the policy planned at this step.
    plan: tuple[tuple[float, float], ...] | None = None


class Policy(Protocol):
    @property
    def name(self) -> str: ...

    def act(self, observation: Observation) -> Action: ...


def bearing_of(detection: Detection, intrinsics: Intrinsics) -> float:
    """Angle (rad, positive to the left) from the optical axis to the detection's centre."""
    u, _ = detection.centre
    return -math.atan2(u - intrinsics.cx, intrinsics.fx)


def best_of_class(detections: tuple[Detection, ...], name: str) -> Detection | None:
    matching = [d for d in detections if d.class_name == name]
    return max(matching, key=lambda d: (d.pixels, d.instance_id), default=None)


def steer(bearing: float, distance: float, observation: Observation,
          config: PolicyConfig) -> Velocity:
    """Toward a goal at ``bearing`` (rad, left positive) and ``distance``: straight at it when the
    way is free, else through the free heading nearest to it (how doorways are passed); in place
    when the goal is outside the view or nothing ahead is free."""
    return steer_searching(bearing, distance, observation, config, None)[0]


def steer_searching(bearing: float, distance: float, observation: Observation,
                    config: PolicyConfig, searching: float | None) -> tuple[Velocity, float | None]:
    """``steer`` for a caller that holds a search turn. With no heading free the robot turns in
    place to find one: by the goal's bearing, or with ``searching`` (the sign of the search turn
    at the step before; None: there was none) on the way it started; the goal out of view
    during a search, through the free heading nearest to it, else on round. Turning by the
    bearing at every step flipped the turn when the bearing lay in a wall 0.2 m ahead: the
    robot dithered on the spot. The velocity, and the sign of the search turn (None: the goal in
    view and a heading free, or out of view with no search under way)."""
    limit = config.max_angular_rps
    profile = observation.clearance_profile
    if not profile:  # no depth yet
        room = observation.front_clearance_m
        linear = config.max_linear_mps if abs(bearing) < 0.35 and room > config.stop_distance_m else 0.0
        return Velocity(linear, max(-limit, min(limit, 2.0 * bearing))), None
    widest = max(abs(h) for h, _ in profile)
    out_of_view = abs(bearing) > widest + 0.1
    if out_of_view and searching is None:  # look toward it first
        return Velocity(0.0, math.copysign(limit * 0.8, bearing)), None
    needed = max(config.stop_distance_m + 0.05, min(distance - 0.3, 1.0))
    free = [h for h, d in profile if d >= needed]
    if not free:
        sign = searching if searching is not None else math.copysign(1.0, bearing if bearing else 1.0)
        return Velocity(0.0, math.copysign(limit * 0.6, sign)), sign
    heading = min(free, key=lambda h: (abs(h - bearing), h))
    nearest = min(profile, key=lambda p: abs(p[0] - bearing))
    if nearest[0] in free and abs(nearest[0] - bearing) < 0.06:
        heading = bearing  # the way to the goal itself is free
    angular = max(-limit, min(limit, 2.0 * heading))
    ahead_free = min(profile, key=lambda p: abs(p[0]))[1] > config.stop_distance_m
    linear = config.max_linear_mps if abs(heading) < 0.35 and ahead_free else 0.0
    return Velocity(linear, angular), searching if out_of_view else None


def approach(detection: Detection, observation: Observation, config: PolicyConfig) -> Velocity:
    """Steer toward a detection in view; stop when it is close."""
    if observation.intrinsics is None:
        return Velocity()
    bearing = bearing_of(detection, observation.intrinsics)
    distance = detection.position[2] if detection.position else math.inf
    if distance <= config.stop_distance_m:
        return Velocity(0.0, max(-config.max_angular_rps, min(config.max_angular_rps, 2.0 * bearing)))
    return steer(bearing, distance, observation, config)
