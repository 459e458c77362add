"""Brains for imported real runs: logs without the ``config.json`` a sim log carries.

A real run has no oracle and no scene. Its brain takes detections from the log's own
``/detections`` (the robot's detector, e.g. mask_rcnn_ros), from a learned detector run on the
logged images, or none; localises with the RGB-D odometry (the ground-plane constraint off unless
asked: a hand-held or Gazebo camera need not stay level); maps; and runs a strategy for the
target the import recorded. The camera mount comes from flags, or from the fixed transforms
of the log's ``/tf_static`` (and never-changing ``/tf``) from the odometry's child frame to the
colour image's frame, or is the identity (the camera frame is the base frame).

Real cameras stamp colour and depth apart, and the brain assembles a frame from images of one
stamp; the feeder pairs each colour image with the nearest depth image (one to one, within a
tolerance, as TUM's associate.py does) and gives the depth its colour image's stamp. A log
without ``/odom`` (a hand-held camera) gets one still odometry tick per frame, so each frame is
localised without a motion prior.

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
from objnav.errors import ObjnavError
from objnav.mapping import MappingConfig
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.perception.detector import CameraFrame, DetectorKind
from objnav.policy import USES_MODEL, PolicyConfig, Strategy, make_policy
from objnav.semantic.model import SemanticModel
from objnav.slam import SlamConfig
from replay.errors import ReplayError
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


class DetectionSource(StrEnum):
    """Where a real run's detections come from."""

    LOGGED = "logged"  # the log's /detections, made on the robot
    NONE = "none"
    TORCHSCRIPT = "torchscript"
    MASKRCNN = "maskrcnn"


LEARNED_SOURCES = {DetectionSource.TORCHSCRIPT: DetectorKind.TORCHSCRIPT,
                   DetectionSource.MASKRCNN: DetectorKind.MASKRCNN}


class MountSource(StrEnum):
    FLAGS = "flags"  # --camera-height / --camera-pitch
    TF = "tf"  # the fixed transforms from the base frame to the camera frame
    IDENTITY = "identity"  # neither: the camera frame is the base frame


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
    odometry: bool = True  # False: the log has no /odom; a still tick per frame stands in

    def __post_init__(self) -> None:
        if not self.target:
            raise ReplayError("a real run's brain needs a navigation target (give --target)")
        if self.detections in LEARNED_SOURCES and not self.weights:
            raise ReplayError(f"the {self.detections.value} detector needs --weights FILE")
        if not self.pairing_s >= 0:
            raise ReplayError(f"colour/depth pairing tolerance must be >= 0 s, got {self.pairing_s}")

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


def _first_frame_ids(reader: LogReader) -> tuple[str, str]:
    """(the odometry's child frame, the colour image's frame), '' where the log has none."""
    present = {t.topic for t in reader.topics()}
    base = camera = ""
    if Topic.ODOM in present:
        first = next(iter(reader.messages([Topic.ODOM])), None)
        base = _frame(str(first.message.child_frame_id)) if first is not None else ""
    first_image = next(iter(reader.messages([Topic.COLOR_IMAGE])), None)
    if first_image is not None:
        camera = _frame(str(first_image.message.header.frame_id))
    return base, camera


def mount_from_tf(reader: LogReader) -> Mount | None:
    """The camera's height and downward pitch over the base frame, from the fixed transforms
    base -> camera (the image frame taken as an optical frame: z forward, y down); None when the
    log does not link the two frames."""
    base, camera = _first_frame_ids(reader)
    if not base or not camera or base == camera:
        return None
    edges = _fixed_edges(reader)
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
    axis = chain[:3, 2]  # the optical axis in the base frame
    pitch = math.asin(max(-1.0, min(1.0, -float(axis[2]))))
    yaw = math.atan2(float(axis[1]), float(axis[0]))
    notes = []
    offset = math.hypot(float(chain[0, 3]), float(chain[1, 3]))
    if offset > UNMODELLED_OFFSET_M:
        notes.append(f"the camera sits {offset:.2f} m off the base's vertical axis")
    if abs(yaw) > UNMODELLED_ANGLE_RAD:
        notes.append(f"it looks {math.degrees(yaw):.1f} deg off the base's forward axis")
    note = ("; ".join(notes) + " (the brain models height and pitch only)") if notes else ""
    return Mount(float(chain[2, 3]), pitch, MountSource.TF, note)


def choose_mount(reader: LogReader, height_m: float | None, pitch_rad: float | None) -> Mount:
    if height_m is not None or pitch_rad is not None:
        return Mount(height_m or 0.0, pitch_rad or 0.0, MountSource.FLAGS)
    return mount_from_tf(reader) or Mount(0.0, 0.0, MountSource.IDENTITY)


# --- the brain --------------------------------------------------------------------------------

def real_brain(config: RealRunConfig, model: SemanticModel | None, detector: Any | None) -> Brain:
    """The brain of a real run; ``detector`` None reads the logged detections, poses and map
    (a policy-only replay)."""
    if config.strategy in USES_MODEL and model is None:
        raise ReplayError(f"strategy {config.strategy.value} needs a semantic model")
    try:
        policy = make_policy(config.strategy, PolicyConfig(
            target=config.target, model=model, robot_radius_m=config.robot_radius_m),
            np.random.default_rng(config.seed))
        slam = SlamConfig(ground_plane=config.ground_plane, camera_height_m=config.camera_height_m,
                          camera_pitch_rad=config.camera_pitch_rad)
        mapping = MappingConfig(robot_radius_m=config.robot_radius_m) if config.mapping else None
    except ObjnavError as err:
        raise ReplayError(f"real-run brain: {err}") from None
    return Brain(detector, policy, BrainConfig(
        camera_height_m=config.camera_height_m, camera_pitch_rad=config.camera_pitch_rad,
        robot_radius_m=config.robot_radius_m, slam=slam, mapping=mapping))


def build_detector(config: RealRunConfig, reader: LogReader) -> tuple[Any, RealRunConfig]:
    """The detector of ``config`` (learned ones from their weights, checked against the hash a
    replayed log recorded), and ``config`` with the weights' hash."""
    from objnav.perception import LearnedOptions
    from objnav.perception import build_detector as build_learned
    from objnav.perception.weights import file_sha256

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


__all__ = ["REALRUN_ATTACHMENT", "DetectionSource", "LoggedDetections", "Mount", "MountSource",
           "NoDetections", "RealRunConfig", "RealRunFeeder", "build_detector", "choose_mount",
           "mount_from_tf", "real_brain"]
