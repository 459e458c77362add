"""Brains for imported real runs: logs without the ``config.json`` a sim log carries.

A real run has no oracle and no scene. Its brain takes detections from the log's own
``/detections`` (the robot's detector, e.g. mask_rcnn_ros), from a learned detector run on the
logged images, or none; localises with the RGB-D odometry sized for real sensors
(``SlamConfig.real_sensor``; the ground-plane constraint off unless asked: a hand-held or Gazebo
camera need not stay level);
maps; and runs a strategy for the target the import recorded. ``--set slam.KEY=VALUE`` and
``mapping.KEY=VALUE`` change those nodes' settings. The camera mount comes from flags, or, in
full (6-DoF), from the fixed transforms of the log's ``/tf_static`` (and never-changing
``/tf``) from the base frame (the odometry's child frame, or without odometry the top of the
fixed tree above the camera) to the colour image's frame, or is the identity.

Real cameras stamp colour and depth apart, and the brain assembles a frame from images of one
stamp; the feeder pairs each colour image with the nearest depth image (one to one, within a
tolerance, as TUM's associate.py does) and gives the depth its colour image's stamp. A log
without ``/odom`` (a hand-held camera) gets one still odometry tick per frame for the policy to
step on; the SLAM then predicts each frame with its own motion model, as it does on a log whose
``/odom`` never moves.

What the brain was built from is the ``realrun.json`` attachment of a replayed log, so that
replaying the replayed log rebuilds the same brain and reproduces it byte for byte.
"""

from __future__ import annotations

import bisect
import copy
import dataclasses
import json
import math
from collections import deque
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import numpy.typing as npt

from objnav.brain import Brain, BrainConfig
from objnav.detector_kinds import DetectorKind
from objnav.errors import ObjnavError
from objnav.mapping import MappingConfig
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.perception.detector import CameraFrame
from objnav.policy import USES_MODEL, PolicyConfig, Strategy, make_policy
from objnav.policy.base import DEFAULT_SEARCH, SearchRevision
from objnav.semantic.model import SemanticModel
from objnav.slam import LATEST_SLAM, SlamConfig, SlamRevision
from replay.errors import ReplayError
from replay.modes import DetectionSource
from replay.reader import LogMessage, LogReader

REALRUN_ATTACHMENT = "realrun.json"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
# TUM's associate.py pairs colour and depth within 20 ms; so does objnav detect.
DEFAULT_PAIRING_S = 0.02
# A /tf edge whose samples all agree within these is a fixed mount, not motion.
FIXED_EDGE_M = 1e-6
FIXED_EDGE_RAD = 1e-6
# Mount offsets the brain does not model (it knows height and pitch only) worth a note.
UNMODELLED_OFFSET_M = 0.05
UNMODELLED_ANGLE_RAD = math.radians(2.0)

Input = tuple[str, Any, int]  # (topic, decoded message, log time) as the brain takes them


LEARNED_SOURCES = {DetectionSource.TORCHSCRIPT: DetectorKind.TORCHSCRIPT,
                   DetectionSource.MASKRCNN: DetectorKind.MASKRCNN}


class MountSource(StrEnum):
    FLAGS = "flags"  # --camera-height / --camera-pitch
    TF = "tf"  # the fixed transforms from the base frame to the camera frame
    # Neither, but odometry: a robot's level, forward-looking camera at its base (REP 103 base
    # axes, the optical frame turned into them).
    IDENTITY = "identity"
    # Neither, and no odometry that moves: a hand-held camera, which is its own base, so that
    # /slam/pose is the camera's (optical frame's) pose, as a TUM sequence's ground truth is.
    CAMERA = "camera"


class SlamProfile(StrEnum):
    """Which SLAM and mapping settings a real run's brain starts from."""

    REAL_SENSOR = "real-sensor"  # SlamConfig.real_sensor(): 640x480 RGB-D at 30 Hz, 10 m depth
    # The simulated robot's settings (what real runs replayed before the profile existed were
    # replayed with: a realrun.json without a profile rebuilds as it was).
    SIM = "sim"


# The mapping of a real run: a keyframe each 20 cm or 20 degrees of the frame-to-frame SLAM
# (a 640x480 keyframe costs the mapping tens of ms; a third of the view is new at 20 degrees).
REAL_MAPPING_KEYFRAME_M = 0.2
REAL_MAPPING_KEYFRAME_RAD = math.radians(20.0)
NODE_SETTINGS = ("slam", "mapping")


@dataclass(frozen=True)
class RealRunConfig:
    """Everything a real run's brain is built from (``realrun.json``)."""

    target: str
    strategy: Strategy = Strategy.SEMANTIC
    model: str = "default"  # a name from datasets/models or a file, for strategies that use one
    seed: int = 0
    detections: DetectionSource = DetectionSource.NONE
    weights: str = ""  # learned detectors: the weights file
    weights_sha256: str = ""
    camera_height_m: float = 0.0
    camera_pitch_rad: float = 0.0
    mount: MountSource = MountSource.IDENTITY
    ground_plane: bool = False
    mapping: bool = True
    robot_radius_m: float = 0.18
    pairing_s: float = DEFAULT_PAIRING_S
    # False: the log has no /odom (a still tick per frame stands in), or one that never moves;
    # the SLAM predicts with its own motion model.
    odometry: bool = True
    slam_profile: SlamProfile = SlamProfile.REAL_SENSOR
    # The sim profile's SLAM revision (objnav.slam.SlamRevision), as the sim's recordings run it.
    slam_revision: SlamRevision = LATEST_SLAM
    # --set slam.KEY=VALUE and mapping.KEY=VALUE, applied in order on the profile's settings.
    node_settings: tuple[tuple[str, str], ...] = ()
    # The camera mount in full (base_T_camera, row-major 4x4) when it came from TF; the
    # height and pitch above are its summary.
    mount_matrix: tuple[float, ...] = ()
    # How the strategy searches and approaches the target (objnav.policy.base.SearchRevision).
    search_revision: SearchRevision = DEFAULT_SEARCH

    def __post_init__(self) -> None:
        if not self.target:
            raise ReplayError("a real run's brain needs a navigation target (give --target)")
        if self.detections in LEARNED_SOURCES and not self.weights:
            raise ReplayError(f"the {self.detections.value} detector needs --weights FILE")
        if not self.pairing_s >= 0:
            raise ReplayError(f"colour/depth pairing tolerance must be >= 0 s, got {self.pairing_s}")
        if self.mount_matrix and len(self.mount_matrix) != 16:
            raise ReplayError(f"the camera mount needs 16 values (a 4x4 matrix), got "
                              f"{len(self.mount_matrix)}")

    def to_json(self) -> str:
        values = {k: (v.value if isinstance(v, StrEnum) else v)
                  for k, v in dataclasses.asdict(self).items()}
        return json.dumps(values, indent=2, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, origin: str) -> RealRunConfig:
        try:
            values = json.loads(text)
            if not isinstance(values, dict):
                raise TypeError("not a JSON object")
            known = {f.name for f in dataclasses.fields(cls)}
            unknown = sorted(set(values) - known)
            if unknown:
                raise KeyError(f"unknown fields {', '.join(unknown)}")
            values["strategy"] = Strategy(values.get("strategy", Strategy.SEMANTIC.value))
            values["detections"] = DetectionSource(values.get("detections",
                                                              DetectionSource.NONE.value))
            values["mount"] = MountSource(values.get("mount", MountSource.IDENTITY.value))
            values["slam_profile"] = SlamProfile(values.get("slam_profile",
                                                            SlamProfile.SIM.value))
            # Brains replayed before the SLAM revisions ran the original sim SLAM.
            values["slam_revision"] = SlamRevision(
                values.get("slam_revision", SlamRevision.ORIGINAL))
            values["node_settings"] = tuple((str(k), str(v))
                                            for k, v in values.get("node_settings", ()))
            values["mount_matrix"] = tuple(float(v) for v in values.get("mount_matrix", ()))
            # Brains replayed before the search revisions searched as the first one.
            values["search_revision"] = SearchRevision(
                values.get("search_revision", SearchRevision.ORIGINAL))
            return cls(**values)
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            raise ReplayError(f"{origin}: not a real-run configuration: {err}") from None


# --- detections --------------------------------------------------------------------------------

class LoggedDetections:
    """The log's own detections, given back for the frame of the same (or nearest) stamp."""

    def __init__(self, by_stamp: dict[int, tuple[c.Detection, ...]], tolerance_ns: int) -> None:
        self._by_stamp = by_stamp
        self._stamps = sorted(by_stamp)
        self._tolerance_ns = tolerance_ns

    @classmethod
    def from_log(cls, reader: LogReader, tolerance_ns: int) -> LoggedDetections:
        found: dict[int, tuple[c.Detection, ...]] = {}
        for message in reader.messages([Topic.DETECTIONS]):
            found.setdefault(c.time_from_msg(message.message.header.stamp),
                             tuple(c.detections_from_msg(message.message)))
        return cls(found, tolerance_ns)

    @property
    def kind(self) -> NoReturn:
        # DetectorKind names detectors objnav runs; these detections were made on the robot.
        raise ReplayError("logged detections were made by the robot's own detector, of no "
                          "objnav detector kind")

    @property
    def needs_instances(self) -> bool:
        return False

    def detect(self, frame: CameraFrame) -> list[c.Detection]:
        i = bisect.bisect_left(self._stamps, frame.stamp_ns)
        nearest = [s for s in self._stamps[max(0, i - 1):i + 1]
                   if abs(s - frame.stamp_ns) <= self._tolerance_ns]
        if not nearest:
            return []
        best = min(nearest, key=lambda s: (abs(s - frame.stamp_ns), s))
        return list(self._by_stamp[best])


class NoDetections:
    """No detector: the brain localises and maps, and the policy explores without detections."""

    @property
    def kind(self) -> NoReturn:
        raise ReplayError("a replay without detections has no detector kind")

    @property
    def needs_instances(self) -> bool:
        return False

    def detect(self, frame: CameraFrame) -> list[c.Detection]:
        return []


# --- the camera mount from TF -----------------------------------------------------------------

@dataclass(frozen=True)
class Mount:
    height_m: float
    pitch_rad: float
    source: MountSource
    note: str = ""
    matrix: tuple[float, ...] = ()  # base_T_camera (row-major 4x4) in full, from TF


def _frame(name: str) -> str:
    return name.strip().lstrip("/")


def _edge_matrix(transform: Any) -> npt.NDArray[np.float64]:
    from scipy.spatial.transform import Rotation

    t, q = transform.transform.translation, transform.transform.rotation
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat([float(q.x), float(q.y), float(q.z), float(q.w)]).as_matrix()
    matrix[:3, 3] = [float(t.x), float(t.y), float(t.z)]
    return matrix


def _fixed_edges(reader: LogReader) -> dict[str, tuple[str, npt.NDArray[np.float64]]]:
    """child -> (parent, parent_T_child) for the transforms that never change: every one on
    /tf_static, and those on /tf whose samples all agree."""
    from objnav.slam.geometry import rotation_angle

    present = {t.topic for t in reader.topics()}
    edges: dict[str, tuple[str, npt.NDArray[np.float64]]] = {}
    moving: set[str] = set()
    for topic in (TF_STATIC_TOPIC, TF_TOPIC):
        if topic not in present:
            continue
        for message in reader.messages([topic]):
            for transform in message.message.transforms:
                child, parent = _frame(transform.child_frame_id), _frame(transform.header.frame_id)
                matrix = _edge_matrix(transform)
                if topic == TF_STATIC_TOPIC:
                    edges[child] = (parent, matrix)
                    continue
                if child in moving or (child in edges and edges[child][0] != parent):
                    continue
                known = edges.get(child)
                if known is not None:
                    step = np.linalg.inv(known[1]) @ matrix
                    if (np.linalg.norm(step[:3, 3]) > FIXED_EDGE_M
                            or rotation_angle(step) > FIXED_EDGE_RAD):
                        moving.add(child)
                        del edges[child]
                        continue
                edges[child] = (parent, matrix)
    return edges


def _image_frame(reader: LogReader) -> str:
    first_image = next(iter(reader.messages([Topic.COLOR_IMAGE])), None)
    return _frame(str(first_image.message.header.frame_id)) if first_image is not None else ""


def _odometry_frame(reader: LogReader) -> str:
    """The odometry's child frame; '' where the log has no /odom."""
    if Topic.ODOM not in {t.topic for t in reader.topics()}:
        return ""
    first = next(iter(reader.messages([Topic.ODOM])), None)
    return _frame(str(first.message.child_frame_id)) if first is not None else ""


def _chain(edges: dict[str, tuple[str, npt.NDArray[np.float64]]], base: str,
           camera: str) -> npt.NDArray[np.float64] | None:
    """base_T_camera through the fixed edges; None when they do not link the two."""
    chain = np.eye(4)
    frame = camera
    seen = {camera}
    while frame != base:
        link = edges.get(frame)
        if link is None or link[0] in seen:
            return None
        chain = link[1] @ chain
        frame = link[0]
        seen.add(frame)
    return chain


def _tree_root(edges: dict[str, tuple[str, npt.NDArray[np.float64]]], camera: str) -> str:
    """The frame the fixed edges above ``camera`` end in (the robot's base, on a log without
    odometry); ``camera`` itself when none leads up from it."""
    frame, seen = camera, {camera}
    while frame in edges and edges[frame][0] not in seen:
        frame = edges[frame][0]
        seen.add(frame)
    return frame


def mount_from_tf(reader: LogReader) -> Mount | None:
    """The camera's mount on the base frame from the fixed transforms base -> camera (the image
    frame taken as an optical frame: z forward, y down), in full, with its height and downward
    pitch; the base is the odometry's child frame, or without odometry the top of the fixed
    tree above the camera. None when the log does not link the two frames."""
    camera = _image_frame(reader)
    if not camera:
        return None
    edges = _fixed_edges(reader)
    base = _odometry_frame(reader) or _tree_root(edges, camera)
    if base == camera:
        return None
    chain = _chain(edges, base, camera)
    if chain is None:
        return None
    axis = chain[:3, 2]  # the optical axis in the base frame
    pitch = math.asin(max(-1.0, min(1.0, -float(axis[2]))))
    yaw = math.atan2(float(axis[1]), float(axis[0]))
    notes = []
    offset = math.hypot(float(chain[0, 3]), float(chain[1, 3]))
    if offset > UNMODELLED_OFFSET_M:
        notes.append(f"the camera sits {offset:.2f} m off the base's vertical axis")
    if abs(yaw) > UNMODELLED_ANGLE_RAD:
        notes.append(f"it looks {math.degrees(yaw):.1f} deg off the base's forward axis")
    note = ("; ".join(notes) + " (kept: the SLAM uses the full mount)") if notes else ""
    return Mount(float(chain[2, 3]), pitch, MountSource.TF, note,
                 tuple(float(v) for v in chain.reshape(-1)))


def still_odometry(reader: LogReader) -> bool:
    """Whether the log's /odom never moves (a driver publishing a constant pose): its
    prediction then carries no motion."""
    first: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    for message in reader.messages([Topic.ODOM]):
        pose = c.odometry_from_msg(message.message).pose
        if first is None:
            first = (pose.position, pose.orientation)
        elif (pose.position, pose.orientation) != first:
            return False
    return first is not None


# base_T_camera of a camera that is its own base (row-major 4x4).
CAMERA_IS_BASE = tuple(float(v) for v in np.eye(4).reshape(-1))


def choose_mount(reader: LogReader, height_m: float | None, pitch_rad: float | None, *,
                 odometry: bool = True) -> Mount:
    """The flags' mount when given, else the one TF gives, else the identity: a forward-looking
    camera at the base of a robot with ``odometry``, the camera itself without."""
    if height_m is not None or pitch_rad is not None:
        return Mount(height_m or 0.0, pitch_rad or 0.0, MountSource.FLAGS)
    found = mount_from_tf(reader)
    if found is not None:
        return found
    if odometry:
        return Mount(0.0, 0.0, MountSource.IDENTITY)
    return Mount(0.0, 0.0, MountSource.CAMERA, matrix=CAMERA_IS_BASE)


# --- the brain --------------------------------------------------------------------------------

def node_configs(config: RealRunConfig) -> tuple[SlamConfig, MappingConfig | None]:
    """The SLAM and mapping settings of a real run: its profile's, the mount, then its
    ``node_settings``."""
    from replay.settings import apply_setting

    if config.slam_profile is SlamProfile.SIM:
        slam = SlamConfig.simulated(config.slam_revision, ground_plane=config.ground_plane,
                                    camera_height_m=config.camera_height_m,
                                    camera_pitch_rad=config.camera_pitch_rad, undistort=False)
        mapping = MappingConfig(robot_radius_m=config.robot_radius_m, lost_keyframes=True)
    else:
        slam = SlamConfig.real_sensor(ground_plane=config.ground_plane,
                                      camera_height_m=config.camera_height_m,
                                      camera_pitch_rad=config.camera_pitch_rad,
                                      camera_mount=config.mount_matrix)
        mapping = MappingConfig(robot_radius_m=config.robot_radius_m,
                                keyframe_distance_m=REAL_MAPPING_KEYFRAME_M,
                                keyframe_angle_rad=REAL_MAPPING_KEYFRAME_RAD)
    nodes: dict[str, Any] = {"slam": slam, "mapping": mapping}
    for key, value in config.node_settings:
        node, _, rest = key.partition(".")
        nodes[node] = apply_setting(nodes[node], rest, value, key)
    return nodes["slam"], nodes["mapping"] if config.mapping else None


def real_brain(config: RealRunConfig, model: SemanticModel | None, detector: Any | None) -> Brain:
    """The brain of a real run; ``detector`` None reads the logged detections, poses and map
    (a policy-only replay)."""
    if config.strategy in USES_MODEL and model is None:
        raise ReplayError(f"strategy {config.strategy.value} needs a semantic model")
    try:
        policy = make_policy(config.strategy, PolicyConfig(
            target=config.target, model=model, robot_radius_m=config.robot_radius_m,
            search_revision=config.search_revision),
            np.random.default_rng(config.seed))
        slam, mapping = node_configs(config)
    except ObjnavError as err:
        raise ReplayError(f"real-run brain: {err}") from None
    sim = config.slam_profile is SlamProfile.SIM
    return Brain(detector, policy, BrainConfig(
        camera_height_m=config.camera_height_m, camera_pitch_rad=config.camera_pitch_rad,
        robot_radius_m=config.robot_radius_m, slam=slam, mapping=mapping,
        wheel_odometry=config.odometry or sim))


def build_detector(config: RealRunConfig, reader: LogReader) -> tuple[Any, RealRunConfig]:
    """The detector of ``config`` (learned ones from their weights, checked against the hash a
    replayed log recorded), and ``config`` with the weights' hash."""
    from objnav.hashing import file_sha256
    from objnav.perception import LearnedOptions
    from objnav.perception import build_detector as build_learned

    tolerance_ns = round(config.pairing_s * 1e9)
    if config.detections is DetectionSource.LOGGED:
        return LoggedDetections.from_log(reader, tolerance_ns), config
    if config.detections is DetectionSource.NONE:
        return NoDetections(), config
    weights = Path(config.weights)
    try:
        detector = build_learned(LEARNED_SOURCES[config.detections], LearnedOptions(weights))
        digest = file_sha256(weights)
    except ObjnavError as err:
        raise ReplayError(str(err)) from None
    if config.weights_sha256 and digest != config.weights_sha256:
        raise ReplayError(f"{weights}: not the weights this log was replayed with (SHA-256 "
                          f"{digest[:12]}…, the log says {config.weights_sha256[:12]}…)")
    return detector, dataclasses.replace(config, weights_sha256=digest)


# --- feeding the logged messages --------------------------------------------------------------

def _replaced(message: Any, **changes: Any) -> Any:
    if dataclasses.is_dataclass(message) and not isinstance(message, type):
        return dataclasses.replace(message, **changes)
    changed = copy.copy(message)  # a message restored from a snapshot (a plain namespace)
    for name, value in changes.items():
        setattr(changed, name, value)
    return changed


class RealRunFeeder:
    """Logged messages in, brain inputs out: colour and depth paired into frames of one stamp,
    a still odometry tick per frame when the log has no /odom, the rest passed through."""

    def __init__(self, config: RealRunConfig) -> None:
        self._tolerance_ns = round(config.pairing_s * 1e9)
        self._odometry = config.odometry
        self._colour: deque[tuple[int, Any]] = deque()  # (stamp, message), oldest first
        self._depth: deque[tuple[int, Any]] = deque()
        self._last_log_ns = 0
        self.unpaired = 0  # colour images no depth image came near

    def feed(self, message: LogMessage) -> list[Input]:
        self._last_log_ns = message.log_time_ns
        if message.topic == Topic.COLOR_IMAGE:
            self._colour.append((c.time_from_msg(message.message.header.stamp), message.message))
        elif message.topic == Topic.DEPTH_IMAGE:
            depth_stamp = c.time_from_msg(message.message.header.stamp)
            self._depth.append((depth_stamp, message.message))
        else:
            return [(message.topic, message.message, message.log_time_ns)]
        return self._pairs(final=False)

    def finish(self) -> list[Input]:
        """The frames still waiting for a depth image that will not come (the log ended)."""
        return self._pairs(final=True)

    def _pairs(self, final: bool) -> list[Input]:
        out: list[Input] = []
        while self._colour:
            stamp, colour = self._colour[0]
            # Depth images come in stamp order: once one at or after the colour image's stamp
            # has come, no later one is nearer.
            if not final and not any(d >= stamp for d, _ in self._depth):
                break
            self._colour.popleft()
            near = [(abs(d - stamp), i) for i, (d, _) in enumerate(self._depth)
                    if abs(d - stamp) <= self._tolerance_ns]
            # Depth older than this colour image by more than the tolerance matches nothing later.
            if not near:
                self.unpaired += 1
                self._drop_depth_before(stamp - self._tolerance_ns)
                continue
            _, index = min(near)
            depth_stamp, depth = self._depth[index]
            del self._depth[index]
            self._drop_depth_before(stamp - self._tolerance_ns)
            if depth_stamp != stamp:
                depth = _replaced(depth, header=_replaced(depth.header, stamp=colour.header.stamp))
            out.append((Topic.COLOR_IMAGE.value, colour, self._last_log_ns))
            out.append((Topic.DEPTH_IMAGE.value, depth, self._last_log_ns))
            if not self._odometry:
                still = c.Odometry(stamp, c.Pose())
                out.append((Topic.ODOM.value, c.odometry_to_msg(still), self._last_log_ns))
        return out

    def _drop_depth_before(self, stamp_ns: int) -> None:
        while self._depth and self._depth[0][0] < stamp_ns:
            self._depth.popleft()


REAL_INPUTS = (Topic.CAMERA_INFO, Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE)
# What a replayed real run carries besides its inputs and outputs: ground truth and the TF tree.
REAL_COPIED = (Topic.GROUND_TRUTH_POSE.value, TF_TOPIC, TF_STATIC_TOPIC)


__all__ = ["NODE_SETTINGS", "REALRUN_ATTACHMENT", "DetectionSource", "LoggedDetections", "Mount",
           "MountSource", "NoDetections", "RealRunConfig", "RealRunFeeder", "SlamProfile",
           "build_detector", "choose_mount", "mount_from_tf", "node_configs", "real_brain",
           "still_odometry"]
