"""The oracle, the lower bound: it knows the scene. From the true free space it computes the
travel time to the zone within reach of the target instances (fast marching, slower near
obstacles so that the path keeps clear of corners), drives down it to the nearest instance and
turns to face it. Its knowledge (``PolicyConfig.ground_truth``) is in the scene's frame; the
robot's pose is the odometry's (or the map's), whose origin is the start pose. Knowing the scene,
it also keeps that pose from drifting: each frame's depth points are fitted to the scene's walls
and furniture (``SceneLocaliser``)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from objnav.messages.convert import Decision, DecisionMode, Pose, Velocity
from objnav.policy.base import (
    Action,
    DecisionCount,
    GroundTruth,
    Observation,
    PolicyConfig,
    SearchRevision,
)
from objnav.policy.errors import PolicyError
from objnav.policy.navigation import Navigator

# The goal zone stops short of the success radius by this much: SLAM's pose is not exact.
ZONE_MARGIN_M = 0.2
CLEARANCE_M = 0.4  # speed drops inside this distance of obstacles
MARGIN_M = 0.1
LOOKAHEAD_M = 0.3
FACING_RAD = 0.08
# Fitting depth points to the scene: points used per frame, iterations, what counts as a point
# on an obstacle (farther ones are furniture the raster lacks, or noise), the damping and the
# largest step per iteration.
FIT_POINTS = 300
FIT_MIN_POINTS = 30
FIT_ITERATIONS = 4
FIT_INLIER_M = 0.3
FIT_DAMPING = 5.0
FIT_MAX_STEP_M = 0.05
FIT_MAX_TURN = 0.02
# SearchRevision.SIDES_FIRST: the goal zone holds only cells that see the target (the line from
# the cell to it crosses no obstacle but what the target stands on); in the zone and facing the
# target this long with the episode going on (the target not in view from there after all), the
# cells within GIVE_UP_M of the robot leave the zone.
FACING_NS = 3_000_000_000
GIVE_UP_M = 0.4
# SearchRevision.GIVEN_UP_KEPT: walls block the line of sight (visible_cells' walls_block), and
# driving to the zone STALL_NS without STALL_PROGRESS_S less travel time, the zone is given up.
STALL_NS = 10_000_000_000
STALL_PROGRESS_S = 0.2


def distance_to_box(gx: npt.NDArray[np.float64], gy: npt.NDArray[np.float64],
                    box: tuple[float, float, float, float, float]) -> npt.NDArray[np.float64]:
    """Distance from each point to a rotated rectangle (0 inside)."""
    cx, cy, sx, sy, yaw = box
    lx, ly = gx - cx, gy - cy
    cos, sin = math.cos(yaw), math.sin(yaw)
    u = np.abs(cos * lx + sin * ly) - sx / 2
    v = np.abs(-sin * lx + cos * ly) - sy / 2
    return np.asarray(np.hypot(np.maximum(u, 0), np.maximum(v, 0)))


def visible_cells(truth: GroundTruth, gx: npt.NDArray[np.float64], gy: npt.NDArray[np.float64],
                  near: npt.NDArray[np.bool_], walls_block: bool = False) -> npt.NDArray[np.bool_]:
    """Which of the cells ``near`` (cell centres ``gx``, ``gy``) see a target: the line from the
    cell to the target's centre crosses no obstacle cell but those of the obstacles under or
    touching the target (the table it stands on). With ``walls_block`` (SearchRevision.
    GIVEN_UP_KEPT) the walls are never among those: a bed that touches a wall made every wall
    connected to it count as the bed, and cells in the next room "saw" a teddy bear on it."""
    seeing = np.zeros(near.shape, dtype=bool)
    if truth.obstacles is None or not near.any():
        return near.copy()
    res = truth.resolution
    walls = truth.walls if walls_block and truth.walls is not None else None
    labels, _ = ndimage.label(truth.obstacles if walls is None else truth.obstacles & ~walls,
                              structure=np.ones((3, 3), dtype=bool))
    rows, cols = np.nonzero(near)
    for box in truth.targets:
        touching = truth.obstacles & (distance_to_box(gx, gy, box) <= res)
        support = np.isin(labels, np.unique(labels[touching]))
        if walls is not None:
            support &= labels > 0
        blocking = truth.obstacles & ~support
        cx, cy = box[0], box[1]
        x0, y0 = gx[rows, cols], gy[rows, cols]
        count = max(2, math.ceil(float(np.hypot(cx - x0, cy - y0).max()) / (res / 2)) + 1)
        along = np.linspace(0.0, 1.0, count)[None, :]
        sr = np.floor((y0[:, None] + along * (cy - y0)[:, None] - truth.origin[1]) / res).astype(np.intp)
        sc = np.floor((x0[:, None] + along * (cx - x0)[:, None] - truth.origin[0]) / res).astype(np.intp)
        inside = (sr >= 0) & (sr < blocking.shape[0]) & (sc >= 0) & (sc < blocking.shape[1])
        hit = np.zeros(sr.shape, dtype=bool)
        hit[inside] = blocking[sr[inside], sc[inside]]
        seeing[rows, cols] |= ~hit.any(axis=1)
    return seeing


class SceneLocaliser:
    """Keeps the robot's pose in the scene from drifting with the odometry: each frame's depth
    points are fitted to the scene's walls and furniture (a few Gauss-Newton steps on their
    distance to the nearest obstacle), and the correction is kept for the poses that follow."""

    def __init__(self, truth: GroundTruth) -> None:
        assert truth.obstacles is not None
        self.truth = truth
        res = truth.resolution
        self.field = ndimage.distance_transform_edt(~truth.obstacles) * res
        self.grad_y, self.grad_x = np.gradient(self.field, res)
        self.correction = np.eye(3)  # scene_T_scene: applied to the pose from the odometry

    def _sample(self, grid: npt.NDArray[np.float64], x: npt.NDArray[np.float64],
                y: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        t = self.truth
        rows = (y - t.origin[1]) / t.resolution - 0.5
        cols = (x - t.origin[0]) / t.resolution - 0.5
        return np.asarray(ndimage.map_coordinates(grid, [rows, cols], order=1, mode="nearest"))

    def pose(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """The corrected scene pose of one the odometry puts at (x, y, yaw)."""
        c = self.correction
        return (float(c[0, 0] * x + c[0, 1] * y + c[0, 2]), float(c[1, 0] * x + c[1, 1] * y + c[1, 2]),
                math.remainder(yaw + math.atan2(c[1, 0], c[0, 0]), 2 * math.pi))

    def fit(self, points: npt.NDArray[np.float64], robot: tuple[float, float]) -> None:
        """Refine the correction on depth points (N, 2), already in the scene frame through it."""
        if len(points) < FIT_MIN_POINTS:
            return
        step = max(1, len(points) // FIT_POINTS)
        px, py = points[::step, 0].copy(), points[::step, 1].copy()
        rx, ry = robot
        total = np.eye(3)
        for _ in range(FIT_ITERATIONS):
            d = self._sample(self.field, px, py)
            near = d < FIT_INLIER_M
            if near.sum() < FIT_MIN_POINTS:
                return
            gx, gy = self._sample(self.grad_x, px, py)[near], self._sample(self.grad_y, px, py)[near]
            vx, vy = px[near] - rx, py[near] - ry
            jacobian = np.column_stack([gx, gy, gx * -vy + gy * vx])
            hessian = jacobian.T @ jacobian + FIT_DAMPING * np.diag([1.0, 1.0, 1.0])
            delta = np.linalg.solve(hessian, -jacobian.T @ d[near])
            tx, ty = np.clip(delta[:2], -FIT_MAX_STEP_M, FIT_MAX_STEP_M)
            theta = float(np.clip(delta[2], -FIT_MAX_TURN, FIT_MAX_TURN))
            cos, sin = math.cos(theta), math.sin(theta)
            # A turn about the robot, then a shift.
            step_t = np.array([[cos, -sin, rx - cos * rx + sin * ry + tx],
                               [sin, cos, ry - sin * rx - cos * ry + ty], [0.0, 0.0, 1.0]])
            px, py = (step_t[0, 0] * px + step_t[0, 1] * py + step_t[0, 2],
                      step_t[1, 0] * px + step_t[1, 1] * py + step_t[1, 2])
            rx, ry = rx + tx, ry + ty
            total = step_t @ total
        self.correction = total @ self.correction


class OracleSearch:
    def __init__(self, config: PolicyConfig, rng: np.random.Generator) -> None:
        if config.ground_truth is None:
            raise PolicyError("the oracle strategy needs the scene's ground truth "
                              "(PolicyConfig.ground_truth)")
        self.config = config
        self.truth = config.ground_truth
        self._rng = rng  # unused: the oracle is deterministic; kept for the common signature
        self._sides = config.search_revision >= SearchRevision.SIDES_FIRST
        self._kept = config.search_revision >= SearchRevision.GIVEN_UP_KEPT
        self._excluded = np.zeros(self.truth.free.shape, dtype=bool)  # zone cells given up
        self._travel, self._zone = self._travel_time(self.truth)
        if not np.isfinite(self._travel).any():
            raise PolicyError(f"the oracle finds no free cell within reach of a {config.target}")
        self._navigator = Navigator(config)  # for its back-off when blocked
        self._localiser = SceneLocaliser(self.truth) if self.truth.obstacles is not None else None
        self._decisions = DecisionCount()
        self._started = False
        self._arrived = False
        self._facing_since: int | None = None
        self._stall: tuple[int, float] | None = None  # since when, the least travel time since

    @property
    def name(self) -> str:
        return "oracle"

    def _travel_time(self, truth: GroundTruth) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """Travel time (s at unit speed in the open) to the goal zone over the free space; inf
        outside it and where the zone cannot be reached."""
        import skfmm

        rows, cols = truth.free.shape
        ys = truth.origin[1] + (np.arange(rows) + 0.5) * truth.resolution
        xs = truth.origin[0] + (np.arange(cols) + 0.5) * truth.resolution
        gx, gy = np.meshgrid(xs, ys)
        near = np.full(truth.free.shape, np.inf)
        for box in truth.targets:
            near = np.minimum(near, distance_to_box(gx, gy, box))
        clearance = ndimage.distance_transform_edt(truth.free) * truth.resolution
        # The robot knows the scene but not exactly where it is in it (its pose drifts): paths
        # keep MARGIN_M more than its radius off obstacles wherever the scene allows.
        zone = np.zeros_like(truth.free)
        passable = truth.free
        seeing = (visible_cells(truth, gx, gy, near <= truth.success_radius_m, self._kept)
                  & ~self._excluded
                  if self._sides else None)
        for sees in (seeing, None) if seeing is not None else (None,):
            for passable in (truth.free & (clearance > MARGIN_M), truth.free):
                for reach in (truth.success_radius_m - ZONE_MARGIN_M, truth.success_radius_m):
                    zone = passable & (near <= reach)
                    if sees is not None:
                        zone &= sees
                    if zone.any():
                        break
                if zone.any():
                    break
            if zone.any():
                break
        if not zone.any():
            return np.full(truth.free.shape, np.inf), zone
        # Slower near obstacles: the path keeps to the middle of doors, a little longer than
        # the geodesic.
        speed = np.clip(clearance / CLEARANCE_M, 0.05, 1.0)
        phi = np.ma.MaskedArray(np.where(zone, -1.0, 1.0), mask=~passable)
        try:
            travel = skfmm.travel_time(phi, speed, dx=truth.resolution)
        except ValueError:
            return np.full(truth.free.shape, np.inf), zone
        filled = np.ma.filled(travel, np.inf).astype(np.float64)
        filled[zone] = 0.0
        return filled, zone

    def _gave_up_here(self, stamp_ns: int, x: float, y: float) -> bool:
        """Facing the target in the zone for FACING_NS and the episode still going on: the zone
        near here is given up (True), the travel times computed again."""
        if self._facing_since is None:
            self._facing_since = stamp_ns
        if stamp_ns - self._facing_since <= FACING_NS:
            return False
        self._facing_since = None
        t = self.truth
        rows, cols = t.free.shape
        ys = t.origin[1] + (np.arange(rows) + 0.5) * t.resolution
        xs = t.origin[0] + (np.arange(cols) + 0.5) * t.resolution
        self._excluded |= np.hypot(xs[None, :] - x, ys[:, None] - y) < GIVE_UP_M
        travel, zone = self._travel_time(t)
        if np.isfinite(travel).any():
            self._travel, self._zone, self._arrived = travel, zone, False
        return True

    def _stalled(self, stamp_ns: int, travel: float) -> bool:
        """SearchRevision.GIVEN_UP_KEPT: driving to the zone STALL_NS without STALL_PROGRESS_S
        less travel time (blocked on the way: a gap the pose error makes too narrow), the zone
        is given up (True) and the travel times computed again."""
        if not math.isfinite(travel) or self._stall is None or travel < self._stall[1] - STALL_PROGRESS_S:
            self._stall = (stamp_ns, travel) if math.isfinite(travel) else None
            return False
        if stamp_ns - self._stall[0] <= STALL_NS:
            return False
        self._stall = None
        self._excluded |= self._zone
        travel_time, zone = self._travel_time(self.truth)
        if not np.isfinite(travel_time).any():
            return False
        self._travel, self._zone, self._arrived = travel_time, zone, False
        return True

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        t = self.truth
        return (math.floor((y - t.origin[1]) / t.resolution),
                math.floor((x - t.origin[0]) / t.resolution))

    def _centre(self, row: int, col: int) -> tuple[float, float]:
        t = self.truth
        return (t.origin[0] + (col + 0.5) * t.resolution, t.origin[1] + (row + 0.5) * t.resolution)

    def _inside(self, row: int, col: int) -> bool:
        rows, cols = self._travel.shape
        return bool(0 <= row < rows and 0 <= col < cols)

    def _next_point(self, x: float, y: float) -> tuple[float, float] | None:
        """The cell of least travel time within LOOKAHEAD_M: the steepest way down."""
        row, col = self._cell(x, y)
        reach = math.ceil(LOOKAHEAD_M / self.truth.resolution)
        r0, c0 = max(0, row - reach), max(0, col - reach)
        window = self._travel[r0:row + reach + 1, c0:col + reach + 1].copy()
        if window.size == 0:
            return None
        dr, dc = np.indices(window.shape)
        window[np.hypot(dr + r0 - row, dc + c0 - col) * self.truth.resolution > LOOKAHEAD_M] = np.inf
        best = np.unravel_index(int(np.argmin(window)), window.shape)
        if not np.isfinite(window[best]):
            return None
        return self._centre(int(best[0]) + r0, int(best[1]) + c0)

    def path(self, x: float, y: float, max_steps: int = 2000) -> tuple[tuple[float, float], ...]:
        """The descent from (x, y) to the goal zone, in the scene's frame."""
        points = [(x, y)]
        for _ in range(max_steps):
            row, col = self._cell(*points[-1])
            if self._inside(row, col) and self._zone[row, col]:
                break
            following = self._next_point(*points[-1])
            if following is None or following == points[-1]:
                break
            points.append(following)
        return tuple(points)

    def _nearest_target(self, x: float, y: float) -> tuple[float, float]:
        gx, gy = np.array([x]), np.array([y])
        box = min(self.truth.targets, key=lambda b: (float(distance_to_box(gx, gy, b)[0]), b))
        return box[0], box[1]

    def _localise(self, observation: Observation, x: float, y: float,
                  yaw: float) -> tuple[float, float, float]:
        """The pose corrected by fitting this step's depth points (if any) to the scene."""
        assert self._localiser is not None
        localiser = self._localiser
        points = observation.obstacles
        if points is not None and len(points):
            sx, sy, start_yaw = self.truth.start
            cos, sin = math.cos(start_yaw), math.sin(start_yaw)
            wx = sx + cos * points[:, 0] - sin * points[:, 1]
            wy = sy + sin * points[:, 0] + cos * points[:, 1]
            c = localiser.correction
            here = localiser.pose(x, y, yaw)
            localiser.fit(np.column_stack([c[0, 0] * wx + c[0, 1] * wy + c[0, 2],
                                           c[1, 0] * wx + c[1, 1] * wy + c[1, 2]]), here[:2])
        return localiser.pose(x, y, yaw)

    def _decide(self, observation: Observation, mode: DecisionMode, reason: str,
                goal: tuple[float, float]) -> Decision:
        mx, my = self.truth.to_map(*goal)
        decision = Decision(
            stamp_ns=observation.stamp_ns, sequence=self._decisions.take(), mode=mode,
            strategy=self.name, target=self.config.target, chosen_class=self.config.target,
            chosen_score=1.0, goal=Pose.from_xy_yaw(mx, my, 0.0), reason=reason,
            frame_id=observation.odom.frame_id)
        return decision

    def act(self, observation: Observation) -> Action:
        config = self.config
        mx, my = observation.odom.pose.position[:2]
        x, y, yaw = self.truth.from_map(mx, my, observation.odom.pose.yaw)
        if self._localiser is not None:
            x, y, yaw = self._localise(observation, x, y, yaw)
        target = self._nearest_target(x, y)
        decision = None
        plan = None
        row, col = self._cell(x, y)
        in_zone = self._inside(row, col) and bool(self._zone[row, col])
        if not self._started:
            self._started = True
            cost = float(self._travel[row, col]) if self._inside(row, col) else math.inf
            route = self.path(x, y)
            plan = tuple(self.truth.to_map(px, py) for px, py in route)
            length = sum(math.dist(a, b) for a, b in itertools.pairwise(route))
            if not in_zone:
                decision = self._decide(
                    observation, DecisionMode.APPROACH_TARGET,
                    f"oracle: shortest path to the {config.target}, {length:.1f} m"
                    + ("" if math.isfinite(cost) else " (start off the free space)"), target)
        if in_zone:
            self._stall = None
            bearing = math.remainder(math.atan2(target[1] - y, target[0] - x) - yaw, 2 * math.pi)
            if not self._arrived:
                self._arrived = True
                decision = self._decide(observation, DecisionMode.STOP,
                                        f"within reach of the {config.target}: facing it", target)
            if abs(bearing) <= FACING_RAD:
                if self._sides and self._gave_up_here(observation.stamp_ns, x, y):
                    decision = self._decide(
                        observation, DecisionMode.APPROACH_TARGET,
                        f"the {config.target} is not in view from here: another side", target)
                    return Action(Velocity(), decision, plan)
                return Action(Velocity(), decision, plan)
            self._facing_since = None
            turn = max(-config.max_angular_rps, min(config.max_angular_rps, 2.5 * bearing))
            return Action(Velocity(0.0, math.copysign(max(abs(turn), 0.3), bearing)), decision, plan)
        if self._kept and self._stalled(observation.stamp_ns, float(self._travel[row, col])
                                        if self._inside(row, col) else math.inf):
            decision = self._decide(
                observation, DecisionMode.APPROACH_TARGET,
                f"no way on to the {config.target} from here: another side", target)
        waypoint = self._next_point(x, y)
        if waypoint is None:  # off the free space (pose error): back towards it
            return Action(Velocity(-0.1, 0.0), decision, plan)
        bearing = math.remainder(math.atan2(waypoint[1] - y, waypoint[0] - x) - yaw, 2 * math.pi)
        # Through what the camera shows free: the pose drifts a little from the scene's frame.
        velocity = self._navigator.steer(bearing, float(self._travel[row, col])
                                         if self._inside(row, col) else 1.0, observation)
        return Action(self._navigator.unstick(observation, velocity), decision, plan)
