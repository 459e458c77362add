"""The brain: input messages in, output messages out, one deterministic step per message.

It never touches files, clocks or the simulator; time comes only from message stamps. That is
what makes a live run and its replay the same computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from objnav.mapping import Mapper, MappingConfig
from objnav.mapping.grid import MapGrid
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.messages.annotations import annotations_msg
from objnav.messages.frames import LEGACY_CAMERA_FRAME
from objnav.perception.detector import CameraFrame, Detector
from objnav.policy.base import Observation, Policy
from objnav.slam import Prior, RgbdOdometry, SlamConfig, TrackingStatus, TrackResult
from objnav.slam.geometry import Matrix, invert, matrix_from_pose, planar, pose_from_matrix, yaw_of
from objnav.tf import odometry_tf

Output = tuple[str, Any, int]

MAP_FRAME = "map"
# Odometry kept to meet logged SLAM poses (policy-only replay), by stamp.
ODOM_HISTORY_NS = 2_000_000_000

# Pixels are sampled on this stride when measuring the free space ahead.
CLEARANCE_STRIDE = 4


@dataclass(frozen=True)
class BrainConfig:
    camera_height_m: float = 0.8
    camera_pitch_rad: float = 0.26  # downward tilt of the optical axis
    robot_radius_m: float = 0.18
    # Points lower than this are floor, higher than this pass over the robot.
    obstacle_min_height_m: float = 0.04
    obstacle_max_height_m: float = 1.0
    # Save-on-turn (the paper's values): a frame is saved for the corpus when the heading has
    # turned by more than this much in total within the window.
    save_turn_rad: float = math.radians(45.0)
    save_window_s: float = 5.0
    # Visual odometry (None: the wheel odometry is the pose) and the map built on its keyframes
    # (None: the planner grows its grid from depth points in the odometry frame).
    slam: SlamConfig | None = None
    mapping: MappingConfig | None = None
    # Whether the policy navigates on the SLAM pose and the map's grid, or on the wheel odometry
    # and a grid it grows from depth (SLAM and mapping still run and publish either way).
    policy_on_map: bool = False
    # False: the /odom ticks carry no motion (a hand-held camera's still ticks), so the SLAM
    # predicts each frame with its own motion model instead.
    wheel_odometry: bool = True
    # Whether the brain publishes /tf and draws its detections for Foxglove (off for the
    # configurations of logs that had neither, so that they replay to the same outputs).
    publish_tf: bool = False
    annotate_detections: bool = False


# Headings (rad, left positive) whose free distance the brain measures, within the camera's view.
PROFILE_HEADINGS = tuple(float(h) for h in np.linspace(-0.4, 0.4, 9))


def clearance_profile(depth_mm: npt.NDArray[np.uint16], intrinsics: c.Intrinsics,
                      config: BrainConfig) -> tuple[tuple[float, float], ...]:
    """(heading, free distance) for each of PROFILE_HEADINGS: how far the robot could drive in
    that direction before its footprint meets a depth point in its height band (inf: none)."""
    return _profile_of(_obstacle_points(depth_mm, intrinsics, config), config)


def _profile_of(points: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
                config: BrainConfig) -> tuple[tuple[float, float], ...]:
    ahead, left = points
    corridor = config.robot_radius_m + 0.05
    profile = []
    for heading in PROFILE_HEADINGS:
        along = ahead * math.cos(heading) + left * math.sin(heading)
        across = -ahead * math.sin(heading) + left * math.cos(heading)
        hit = (np.abs(across) < corridor) & (along > 0)
        profile.append((heading, float(along[hit].min()) if np.any(hit) else math.inf))
    return tuple(profile)


def _obstacle_points(depth_mm: npt.NDArray[np.uint16], intrinsics: c.Intrinsics,
                     config: BrainConfig) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Depth points in the robot's height band, on the floor plane: (ahead, left) in metres."""
    depth = depth_mm[::CLEARANCE_STRIDE, ::CLEARANCE_STRIDE].astype(np.float64) / 1000.0
    rows, cols = depth.shape
    v = (np.arange(rows) * CLEARANCE_STRIDE)[:, None]
    u = (np.arange(cols) * CLEARANCE_STRIDE)[None, :]
    y_c = (v - intrinsics.cy) * depth / intrinsics.fy
    lateral = (u - intrinsics.cx) * depth / intrinsics.fx
    cos_p, sin_p = math.cos(config.camera_pitch_rad), math.sin(config.camera_pitch_rad)
    ahead = depth * cos_p - y_c * sin_p
    height = config.camera_height_m - (y_c * cos_p + depth * sin_p)
    solid = ((depth > 0) & (height > config.obstacle_min_height_m)
             & (height < config.obstacle_max_height_m))
    return ahead[solid], -(np.broadcast_to(lateral, depth.shape)[solid])


def front_clearance(depth_mm: npt.NDArray[np.uint16], intrinsics: c.Intrinsics,
                    config: BrainConfig) -> float:
    """Distance (m) to the nearest depth point in the robot's path straight ahead; inf when none."""
    return _front_of(_obstacle_points(depth_mm, intrinsics, config), config)


def _front_of(points: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
              config: BrainConfig) -> float:
    ahead, left = points
    in_path = (np.abs(left) < config.robot_radius_m + 0.05) & (ahead > 0)
    return float(ahead[in_path].min()) if np.any(in_path) else math.inf


_STATES = {TrackingStatus.INITIALISED: c.SlamState.INITIALISING,
           TrackingStatus.TRACKING: c.SlamState.TRACKED, TrackingStatus.LOST: c.SlamState.LOST,
           TrackingStatus.RECOVERED: c.SlamState.RECOVERED}
_PRIORS = {Prior.NONE: c.SlamPrior.NONE, Prior.ODOMETRY: c.SlamPrior.ODOMETRY,
           Prior.MOTION_MODEL: c.SlamPrior.MOTION_MODEL}


def slam_status(result: TrackResult) -> c.SlamStatus:
    """The /slam/status of a tracked frame."""
    reference = result.reference
    return c.SlamStatus(
        stamp_ns=result.stamp_ns, state=_STATES[result.status], prior=_PRIORS[result.prior],
        matches=result.matches, inliers=result.inliers,
        keyframe=reference.index if reference is not None else -1,
        keyframe_stamp_ns=reference.stamp_ns if reference is not None else 0,
        new_keyframe=result.keyframe is not None, frame_id=MAP_FRAME)


class Brain:
    def __init__(self, detector: Detector | None, policy: Policy,
                 config: BrainConfig | None = None) -> None:
        """A brain with ``detector`` None takes its detections from /detections messages (the
        way to replay only the policy of a run, on the perception it logged)."""
        self.detector = detector
        self.policy = policy
        self.config = config or BrainConfig()
        self._intrinsics: c.Intrinsics | None = None
        self._pending: dict[int, dict[str, Any]] = {}
        self._detections: tuple[c.Detection, ...] = ()
        self._frame_stamp: int | None = None
        self._clearance = math.inf
        self._profile: tuple[tuple[float, float], ...] = ()
        self._points: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None
        self._headings: list[tuple[int, float]] = []
        perceives = detector is not None
        slam = self.config.slam
        self._slam = RgbdOdometry(slam) if slam is not None and perceives else None
        mapping = self.config.mapping
        self._mapper = Mapper(mapping) if mapping is not None and self._slam is not None else None
        self._unlocalised: CameraFrame | None = None
        self._last_odom: c.Odometry | None = None
        self._odom_history: dict[int, c.Odometry] = {}
        self._correction: Matrix = np.eye(4)  # map_T_odom
        self._map: MapGrid | None = None
        self._pending_pose: c.StampedPose | None = None
        self._camera_frame = LEGACY_CAMERA_FRAME  # the images' frame, once one has come

    def on_message(self, topic: str, message: Any, log_time_ns: int) -> list[Output]:
        if topic == Topic.CAMERA_INFO:
            self._intrinsics = c.camera_info_from_msg(message)
            return []
        if self.detector is None:
            if topic == Topic.DEPTH_IMAGE and self._intrinsics is not None:
                self._measure(c.image_from_msg(message), self._intrinsics)
            elif topic == Topic.DETECTIONS:
                self._detections = tuple(c.detections_from_msg(message))
                self._frame_stamp = c.time_from_msg(message.header.stamp)
                self._camera_frame = str(message.header.frame_id)
                return self._annotated(message, log_time_ns)
            elif topic == Topic.SLAM_POSE:
                self._adopt_logged_pose(c.pose_stamped_from_msg(message))
            elif topic == Topic.MAP and self.config.mapping is not None:
                self._map = MapGrid(c.grid_from_msg(message), self.config.mapping.robot_radius_m)
        elif topic in (Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE, Topic.INSTANCES):
            return self._on_image(topic, message, log_time_ns)
        if topic == Topic.ODOM:
            return self._on_odometry(message, log_time_ns)
        return []

    def _on_image(self, topic: str, message: Any, log_time_ns: int) -> list[Output]:
        assert self.detector is not None
        stamp = c.time_from_msg(message.header.stamp)
        parts = self._pending.setdefault(stamp, {})
        parts[topic] = message
        needed = {Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE}
        if self.detector.needs_instances:
            needed.add(Topic.INSTANCES)
        if not needed <= parts.keys() or self._intrinsics is None:
            return []
        # Older incomplete frames will never complete once a newer one has.
        for old in [s for s in self._pending if s <= stamp]:
            del self._pending[old]
        frame = CameraFrame(
            stamp_ns=stamp,
            intrinsics=self._intrinsics,
            rgb=c.image_from_msg(parts[Topic.COLOR_IMAGE]),
            depth_mm=c.image_from_msg(parts[Topic.DEPTH_IMAGE]),
            instances=(c.image_from_msg(parts[Topic.INSTANCES])
                       if Topic.INSTANCES in parts else None),
        )
        self._detections = tuple(self.detector.detect(frame))
        self._frame_stamp = stamp
        self._measure(frame.depth_mm, frame.intrinsics)
        if self._slam is not None:
            self._unlocalised = frame  # localised with the odometry of its own stamp
        self._camera_frame = str(parts[Topic.COLOR_IMAGE].header.frame_id)
        detections = c.detections_to_msg(list(self._detections), stamp, self._camera_frame)
        return [(Topic.DETECTIONS, detections, log_time_ns),
                *self._annotated(detections, log_time_ns)]

    def _measure(self, depth_mm: npt.NDArray[np.uint16], intrinsics: c.Intrinsics) -> None:
        """The free space ahead and the obstacle points of a depth frame (one set of points
        for the clearance, the profile and the policy's grid)."""
        points = _obstacle_points(depth_mm, intrinsics, self.config)
        self._clearance = _front_of(points, self.config)
        self._profile = _profile_of(points, self.config)
        self._points = points

    def _annotated(self, detections: Any, log_time_ns: int) -> list[Output]:
        """The detections drawn for Foxglove, from the message (logged or made) alone."""
        if not self.config.annotate_detections:
            return []
        return [(Topic.DETECTION_ANNOTATIONS, annotations_msg(detections), log_time_ns)]

    def _on_odometry(self, message: Any, log_time_ns: int) -> list[Output]:
        raw = c.odometry_from_msg(message)
        outputs: list[Output] = []
        on_map = self.config.policy_on_map
        odom = self._in_map(raw) if on_map else raw
        action = self.policy.act(Observation(
            stamp_ns=odom.stamp_ns, odom=odom, detections=self._detections,
            frame_stamp_ns=self._frame_stamp, front_clearance_m=self._clearance,
            intrinsics=self._intrinsics, clearance_profile=self._profile,
            obstacles=self._take_points(odom), grid=self._map if on_map else None,
            positions=tuple(self._floor_position(d, odom) for d in self._detections)))
        saved = self._save_on_turn(odom)
        if saved is not None:
            outputs.append((Topic.CORPUS_FRAME, c.corpus_frame_to_msg(saved), log_time_ns))
        if action.decision is not None:
            outputs.append((Topic.DECISION, c.decision_to_msg(action.decision), log_time_ns))
        if action.plan is not None:
            path = [c.Pose.from_xy_yaw(x, y, 0.0) for x, y in action.plan]
            outputs.append((Topic.PLAN, c.path_to_msg(odom.stamp_ns, odom.frame_id, path), log_time_ns))
        outputs.append((Topic.CMD_VEL, c.twist_to_msg(action.velocity), log_time_ns))
        if self.config.publish_tf:  # the correction the policy stepped on, as a replay has it
            outputs.append((Topic.TF, odometry_tf(raw, pose_from_matrix(self._correction)),
                            log_time_ns))
        # Localisation and mapping of the frame of this stamp count from the next step on: a
        # policy-only replay reads their logged results after this step's odometry, and must
        # see the same correction and map at every step as the live run did.
        frame = self._unlocalised
        if frame is not None and raw.stamp_ns >= frame.stamp_ns:
            self._unlocalised = None
            outputs.extend(self._localise(frame, raw, log_time_ns))
        self._remember_odometry(raw)
        return outputs

    # --- localisation and mapping ---------------------------------------------------------------

    def _localise(self, frame: CameraFrame, odom: c.Odometry, log_time_ns: int) -> list[Output]:
        """Visual odometry on the frame, from the wheel odometry at its stamp; a keyframe goes
        into the map."""
        assert self._slam is not None
        at_frame = self._odometry_at(frame.stamp_ns, odom)
        result = self._slam.track(frame.stamp_ns, frame.rgb, frame.depth_mm, frame.intrinsics,
                                  at_frame if self.config.wheel_odometry else None)
        pose = c.StampedPose(frame.stamp_ns, MAP_FRAME, pose_from_matrix(result.base_pose))
        # From the pose as published, as a policy-only replay reads it, to the last bit.
        self._correction = np.asarray(matrix_from_pose(pose.pose) @ invert(at_frame))
        outputs: list[Output] = [
            (Topic.SLAM_POSE, c.pose_stamped_to_msg(pose), log_time_ns),
            (Topic.SLAM_STATUS, c.slam_status_to_msg(slam_status(result)), log_time_ns)]
        # A lost frame's pose is the prediction alone: mapped only when the mapping asks for it.
        mapper = self._mapper
        if (mapper is not None and result.keyframe is not None
                and (result.status is not TrackingStatus.LOST or mapper.config.lost_keyframes)
                and mapper.wants(result.camera_pose)):
            mapper.integrate(frame.depth_mm, frame.intrinsics, result.camera_pose)
            grid = mapper.grid_message(frame.stamp_ns, MAP_FRAME)
            if grid is not None:
                # The grid as its message carries it (the resolution a float32), as a
                # policy-only replay reads it: the policy on the map plans on the same cells.
                published = replace(grid, resolution=float(np.float32(grid.resolution)))
                self._map = MapGrid(published, mapper.config.robot_radius_m)
                outputs.append((Topic.MAP, c.grid_to_msg(grid), log_time_ns))
        return outputs

    def _adopt_logged_pose(self, pose: c.StampedPose) -> None:
        """Policy-only replay: the logged SLAM pose corrects the odometry as the live SLAM did."""
        odom = self._odom_history.get(pose.stamp_ns)
        if odom is None:
            self._pending_pose = pose
            return
        self._correction = np.asarray(matrix_from_pose(pose.pose) @ invert(matrix_from_pose(odom.pose)))

    def _remember_odometry(self, odom: c.Odometry) -> None:
        if self.config.slam is None:
            return
        self._last_odom = odom
        self._odom_history[odom.stamp_ns] = odom
        for old in [t for t in self._odom_history if t < odom.stamp_ns - ODOM_HISTORY_NS]:
            del self._odom_history[old]
        pending = self._pending_pose
        if pending is not None and pending.stamp_ns == odom.stamp_ns:
            self._pending_pose = None
            self._adopt_logged_pose(pending)

    def _odometry_at(self, stamp_ns: int, odom: c.Odometry) -> Matrix:
        """odom_T_base at ``stamp_ns``: the message of that stamp, or interpolated on the plane
        between the last two around it (cameras and wheels tick apart on real robots)."""
        now = matrix_from_pose(odom.pose)
        before = self._last_odom
        if odom.stamp_ns == stamp_ns or before is None or before.stamp_ns >= odom.stamp_ns:
            return now
        share = (stamp_ns - before.stamp_ns) / (odom.stamp_ns - before.stamp_ns)
        share = min(1.0, max(0.0, share))
        then = matrix_from_pose(before.pose)
        turn = math.remainder(yaw_of(now) - yaw_of(then), 2 * math.pi)
        return planar(float(then[0, 3] + share * (now[0, 3] - then[0, 3])),
                      float(then[1, 3] + share * (now[1, 3] - then[1, 3])),
                      yaw_of(then) + share * turn)

    def _in_map(self, odom: c.Odometry) -> c.Odometry:
        """The odometry corrected by the latest localisation, in the map frame."""
        if self.config.slam is None:
            return odom
        pose = pose_from_matrix(self._correction @ matrix_from_pose(odom.pose))
        return c.Odometry(odom.stamp_ns, pose, odom.velocity, MAP_FRAME, odom.child_frame_id)

    def _take_points(self, odom: c.Odometry) -> npt.NDArray[np.float64] | None:
        """The newest frame's obstacle points in the odometry frame, once per frame."""
        if self._points is None:
            return None
        ahead, left = self._points
        self._points = None
        (ox, oy, _), yaw = odom.pose.position, odom.pose.yaw
        cos, sin = math.cos(yaw), math.sin(yaw)
        return np.column_stack([ox + ahead * cos - left * sin, oy + ahead * sin + left * cos])

    def _floor_position(self, detection: c.Detection,
                        odom: c.Odometry) -> tuple[float, float] | None:
        """The detection's centre projected on the floor plane, in the odometry frame."""
        if detection.position is None:
            return None
        x_c, y_c, z_c = detection.position  # optical frame: right, down, forward
        pitch = self.config.camera_pitch_rad
        ahead = z_c * math.cos(pitch) - y_c * math.sin(pitch)
        left = -x_c
        (ox, oy, _), yaw = odom.pose.position, odom.pose.yaw
        return (ox + ahead * math.cos(yaw) - left * math.sin(yaw),
                oy + ahead * math.sin(yaw) + left * math.cos(yaw))

    def _save_on_turn(self, odom: c.Odometry) -> c.CorpusFrame | None:
        window_ns = int(self.config.save_window_s * 1e9)
        self._headings.append((odom.stamp_ns, odom.pose.yaw))
        self._headings = [(t, yaw) for t, yaw in self._headings if odom.stamp_ns - t <= window_ns]
        turned = sum(abs(math.remainder(b - a, 2 * math.pi))
                     for (_, a), (_, b) in zip(self._headings, self._headings[1:], strict=False))
        if turned <= self.config.save_turn_rad or self._frame_stamp is None:
            return None
        self._headings = [self._headings[-1]]  # a new window starts after a save
        return c.CorpusFrame(
            stamp_ns=odom.stamp_ns, image_stamp_ns=self._frame_stamp,
            reason=f"turned {math.degrees(turned):.0f} deg within {self.config.save_window_s:g} s",
            heading_change=turned, window=self.config.save_window_s,
            detections=self._detections, frame_id=self._camera_frame)

    @property
    def mapper(self) -> Mapper | None:
        """The mapping node (its OctoMap and grid), when the brain maps."""
        return self._mapper

    @property
    def detections(self) -> tuple[c.Detection, ...]:
        return self._detections
