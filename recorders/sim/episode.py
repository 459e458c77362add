"""The closed loop: the simulator renders, the brain decides, the robot moves; all recorded.

Each control step at time t: camera topics (on camera ticks), odometry and ground truth are
published at t; the brain's outputs are logged at t; the success test runs; then the robot
executes /cmd_vel for one step. Randomness comes from one seed, split per consumer.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from objnav.brain import Brain, BrainConfig
from objnav.mapping import MappingConfig
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.messages.frames import LEGACY_CAMERA_FRAME
from objnav.messages.frames import Frame as TfFrame
from objnav.paths import datasets_dir
from objnav.perception.oracle import OracleConfig, OracleDetector
from objnav.policy import (
    USES_GROUND_TRUTH,
    USES_MODEL,
    GroundTruth,
    PolicyConfig,
    PolicyError,
    Strategy,
    make_policy,
)
from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel
from objnav.semantic.paper import resolve_model
from objnav.slam import SlamConfig
from objnav.tf import ground_truth_tf, static_tf
from recorders.mcap import Attachment, AttachmentKind, LogWriter, RunMetadata
from recorders.sim.camera import CameraConfig
from recorders.sim.errors import SceneError, SimError
from recorders.sim.geometry import Rect
from recorders.sim.metrics import shortest_path_length, spl
from recorders.sim.reachability import FreeSpace, distance_to_rects, free_space, rasterise
from recorders.sim.robot import PlanarPose, Robot, RobotConfig
from recorders.sim.scene import Scene, load_scene

if TYPE_CHECKING:
    from recorders.sim.world import Frame, SimWorld

T = TypeVar("T")
EPISODE_METADATA = "objnav.episode"
NS_PER_S = 1_000_000_000
EPOCH_NS = 1_700_000_000 * NS_PER_S  # sim time 0 in log time


class Outcome(StrEnum):
    SUCCESS = "success"
    TIMEOUT = "timeout"


class FailureCause(StrEnum):
    NONE = ""
    NEVER_SAW_TARGET = "never saw the target"
    SAW_TARGET_NOT_REACHED = "saw the target but did not reach it"
    STUCK = "stuck"


class Localisation(StrEnum):
    SLAM = "slam"  # RGB-D visual odometry, wheel odometry as prior and fallback
    ODOMETRY = "odometry"  # the wheel odometry alone


@dataclass(frozen=True)
class EpisodeConfig:
    scene: str = "apartment"
    target: str = "cup"
    strategy: Strategy = Strategy.RANDOM
    seed: int = 0
    max_time_s: float = 300.0
    control_rate_hz: float = 10.0
    camera_rate_hz: float = 5.0
    success_radius_m: float = 1.0
    min_start_distance_m: float = 3.0
    # The semantic model (a name from datasets/models or a path), for strategies that use one.
    model: str = "default"
    localisation: Localisation = Localisation.SLAM
    # The OctoMap and its passable grid, built on the SLAM keyframes (needs localisation slam).
    mapping: bool = True
    camera: CameraConfig = field(default_factory=CameraConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    oracle: OracleConfig = field(default_factory=OracleConfig)
    # The TF tree (/tf, /tf_static, /ground_truth/tf, REP 105 frame names) and the detections
    # drawn for Foxglove (/detections/annotations).
    publish_tf: bool = True
    annotate_detections: bool = True
    # Whether the policy localises on the SLAM pose and plans on the map's grid (True, what the
    # paper's robot does) or on the wheel odometry and a grid it grows from depth (False, for
    # comparison: record sim --set policy_on_map=false).
    policy_on_map: bool = True

    def __post_init__(self) -> None:
        if not 0 <= self.seed < 2**32:
            raise SimError(f"the seed must be in 0..{2**32 - 1}, got {self.seed}")
        if self.max_time_s <= 0:
            raise SimError(f"max time must be positive, got {self.max_time_s}")
        if self.camera_rate_hz <= 0 or self.control_rate_hz <= 0:
            raise SimError("rates must be positive")
        ratio = self.control_rate_hz / self.camera_rate_hz
        if self.mapping and self.localisation is not Localisation.SLAM:
            raise SimError("mapping needs localisation slam (the map is built on its keyframes)")
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise SimError(f"the control rate ({self.control_rate_hz} Hz) must be a multiple of "
                           f"the camera rate ({self.camera_rate_hz} Hz)")

    @classmethod
    def from_json(cls, text: str) -> EpisodeConfig:
        """The configuration ``to_json`` wrote (the config.json attachment of a sim log)."""
        try:
            values = json.loads(text)
            camera = CameraConfig(**values.pop("camera"))
            robot = RobotConfig(**values.pop("robot"))
            oracle = OracleConfig(**values.pop("oracle"))
            strategy = Strategy(values.pop("strategy"))
            # Logs from before localisation and mapping existed ran on the wheel odometry.
            localisation = Localisation(values.pop("localisation", Localisation.ODOMETRY.value))
            values.setdefault("mapping", False)
            # Nor had they a TF tree or annotations; their camera frame was "camera".
            values.setdefault("publish_tf", False)
            values.setdefault("annotate_detections", False)
            # Nor did their policy use the SLAM pose and the map.
            values.setdefault("policy_on_map", False)
            return cls(**values, strategy=strategy, localisation=localisation, camera=camera,
                       robot=robot, oracle=oracle)
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            raise SimError(f"not an episode configuration: {err}") from None

    def to_json(self) -> str:
        def plain(value: Any) -> Any:
            if isinstance(value, dict):
                return {k: plain(v) for k, v in sorted(value.items())}
            if isinstance(value, list | tuple):
                return [plain(v) for v in value]
            return value.value if isinstance(value, StrEnum) else value
        return json.dumps(plain(asdict(self)), indent=2, sort_keys=True)


@dataclass
class EpisodeResult:
    outcome: Outcome
    cause: FailureCause
    time_s: float
    path_length_m: float
    start: PlanarPose
    end: PlanarPose
    target_seen: bool
    trajectory: list[tuple[float, float, float]]  # (t, x, y)
    decisions: int = 0
    frames: int = 0
    messages: int = 0
    wall_s: float = 0.0
    stage_s: dict[str, float] = field(default_factory=dict)
    shortest_path_m: float = math.inf

    @property
    def spl(self) -> float:
        return spl(self.outcome is Outcome.SUCCESS, self.shortest_path_m, self.path_length_m)

    def metadata(self) -> dict[str, str]:
        """The ``objnav.episode`` record: how the episode ended."""
        return {"outcome": self.outcome.value, "cause": self.cause.value,
                "time_s": f"{self.time_s:.3f}", "path_length_m": f"{self.path_length_m:.4f}",
                "shortest_path_m": f"{self.shortest_path_m:.4f}", "spl": f"{self.spl:.4f}",
                "target_seen": str(self.target_seen).lower(), "decisions": str(self.decisions)}

    @property
    def real_time_factor(self) -> float:
        return self.time_s / self.wall_s if self.wall_s > 0 else math.inf

    def summary_line(self) -> str:
        if self.outcome is Outcome.SUCCESS:
            head = f"success in {self.time_s:.1f} s"
        else:
            head = f"timeout after {self.time_s:.1f} s ({self.cause.value})"
        return f"{head}, path {self.path_length_m:.2f} m"


def resolve_scene(scene: str) -> Path:
    """A scene name from datasets/scenes, or a path to a scene file."""
    candidate = Path(scene)
    if candidate.suffix == ".toml" or candidate.exists():
        return candidate
    named = datasets_dir() / "scenes" / f"{scene}.toml"
    if not named.exists():
        known = sorted(p.stem for p in (datasets_dir() / "scenes").glob("*.toml"))
        raise SceneError(f"{scene}: no such scene (known: {', '.join(known)}; or give a path)")
    return named


def target_footprints(scene: Scene, target: str) -> list[Rect]:
    rects = [f.footprint for f in scene.furniture if f.coco_class == target]
    rects += [o.footprint for o in scene.objects if o.coco_class == target]
    if not rects:
        classes = sorted({cls for _, cls in scene.detectables()})
        raise SimError(f"{scene.source or scene.name}: no {target!r} in the scene "
                       f"(it has: {', '.join(classes)})")
    return rects


def sample_start(space: FreeSpace, targets: list[Rect], rng: np.random.Generator,
                 min_distance: float, success_radius: float) -> PlanarPose:
    """A random pose the robot can leave (``FreeSpace.leavable``: its footprint clear and a
    path as wide as the robot plus clearance from there to the target), at least
    ``min_distance`` from the target. The draw is the one made before starts had to be
    leavable, from every free cell connected to the target, and is made once more, among the
    leavable cells only, when that one is not leavable: so every start drawn before that was
    leavable stays the same, and each leavable cell is still as likely as any other."""
    goal_regions: set[int] = set()
    for rect in targets:
        goal_regions |= space.regions_near(rect, success_radius)
    rows, cols = np.nonzero(space.free & np.isin(space.regions, sorted(goal_regions)))
    xs = space.origin[0] + (cols + 0.5) * space.resolution  # as FreeSpace.centre computes them
    ys = space.origin[1] + (rows + 0.5) * space.resolution
    distance = distance_to_rects(targets, xs, ys)
    for k in np.nonzero(np.abs(distance - min_distance) < 1e-9)[0]:  # a tie: the exact method
        distance[k] = min(r.distance_to_point(float(xs[k]), float(ys[k])) for r in targets)
    far = distance >= min_distance
    candidates = [(int(row), int(col)) for row, col in zip(rows[far], cols[far], strict=True)]
    leavable = space.leavable(targets, success_radius)
    valid = [k for k, cell in enumerate(candidates) if leavable[cell]]
    if not valid:
        raise SimError("no start pose the robot can leave reaches the target from "
                       f"{min_distance} m or more away")
    pick = int(rng.integers(len(candidates)))
    if not leavable[candidates[pick]]:
        pick = valid[int(rng.integers(len(valid)))]
    x, y = space.centre(*candidates[pick])
    return PlanarPose(x, y, float(rng.uniform(-math.pi, math.pi)))


def _seeds(seed: int) -> list[np.random.SeedSequence]:
    """The episode's seed split per consumer: start, odometry, depth noise, detector, policy."""
    return list(np.random.SeedSequence(seed).spawn(5))


def model_bytes(config: EpisodeConfig) -> bytes | None:
    """The model file the episode's strategy uses (attached to its log), or None."""
    if config.strategy not in USES_MODEL:
        return None
    try:
        return resolve_model(config.model).read_bytes()
    except (SemanticError, OSError) as err:
        raise SimError(f"model {config.model!r}: {err}") from None


def load_model_bytes(data: bytes | None, origin: str) -> SemanticModel | None:
    if data is None:
        return None
    try:
        return SemanticModel.from_json(json.loads(data.decode("utf-8")), origin)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise SimError(f"{origin}: not JSON: {err}") from None


def ground_truth(config: EpisodeConfig, scene: Scene) -> GroundTruth:
    """What the oracle strategy knows: the episode's start pose (drawn as run_episode draws it),
    the true free space and the target footprints, all in the scene's frame."""
    space = free_space(scene, config.robot.radius_m)
    targets = target_footprints(scene, config.target)
    start = sample_start(space, targets, np.random.default_rng(_seeds(config.seed)[0]),
                         config.min_start_distance_m, config.success_radius_m)
    return GroundTruth(start=(start.x, start.y, start.yaw), free=space.free, origin=space.origin,
                       resolution=space.resolution,
                       targets=tuple((r.cx, r.cy, r.sx, r.sy, r.yaw) for r in targets),
                       success_radius_m=config.success_radius_m,
                       obstacles=rasterise(scene.obstacles(), space.origin, space.free.shape,
                                           space.resolution))


def episode_brain(config: EpisodeConfig, instance_classes: dict[int, str] | None,
                  model: SemanticModel | None = None, scene: Scene | None = None) -> Brain:
    """The brain of an episode, as built live and as rebuilt for replay; without an instance
    table it has no detector and reads /detections (policy-only replay). Strategies given the
    ground truth read it from ``scene`` (by default the scene ``config`` names)."""
    detector_seed, policy_seed = _seeds(config.seed)[3:]
    detector = None if instance_classes is None else OracleDetector(
        instance_classes, config.oracle,
        seed=int(np.random.default_rng(detector_seed).integers(2**31)))
    if config.strategy in USES_MODEL and model is None:
        raise SimError(f"strategy {config.strategy.value} needs a semantic model")
    truth = None
    if config.strategy in USES_GROUND_TRUTH:
        truth = ground_truth(config, scene or load_scene(resolve_scene(config.scene)))
    try:
        policy = make_policy(config.strategy, PolicyConfig(
            target=config.target, model=model, ground_truth=truth,
            max_linear_mps=config.robot.max_linear_mps,
            max_angular_rps=config.robot.max_angular_rps, robot_radius_m=config.robot.radius_m),
            np.random.default_rng(policy_seed))
    except PolicyError as err:
        raise SimError(f"strategy {config.strategy.value}: {err}") from None
    slam = (SlamConfig(camera_height_m=config.camera.height_m,
                       camera_pitch_rad=config.camera.pitch_rad)
            if config.localisation is Localisation.SLAM else None)
    # The simulated robot maps its lost frames' keyframes on the wheel odometry, as it always
    # has (so logs recorded before the setting existed replay identical).
    mapping = (MappingConfig(max_range_m=min(MappingConfig.max_range_m, config.camera.far_m),
                             robot_radius_m=config.robot.radius_m, lost_keyframes=True)
               if config.mapping else None)
    return Brain(detector, policy, BrainConfig(camera_height_m=config.camera.height_m,
                                               camera_pitch_rad=config.camera.pitch_rad,
                                               robot_radius_m=config.robot.radius_m,
                                               slam=slam, mapping=mapping,
                                               publish_tf=config.publish_tf,
                                               annotate_detections=config.annotate_detections,
                                               policy_on_map=config.policy_on_map))


def target_in_view(frame: Frame, target_ids: set[int], min_pixels: int) -> bool:
    counts = np.bincount(frame.instances.reshape(-1))
    return any(i < len(counts) and counts[i] >= min_pixels for i in target_ids)


class _Stages:
    def __init__(self) -> None:
        self.seconds: dict[str, float] = {"render": 0.0, "brain": 0.0, "record": 0.0,
                                          "physics": 0.0}

    def timed(self, stage: str, action: Callable[[], T]) -> T:
        start = time.perf_counter()
        result = action()
        self.seconds[stage] += time.perf_counter() - start
        return result


def clock_to_msg(t_ns: int) -> Any:
    """/clock at a control step: the sim time as ROS tools with use_sim_time read it. It is the
    log time itself, from the fixed EPOCH_NS (no wall-clock time: the same episode gives the
    same bytes); the brain never reads it."""
    from objnav.messages.typestore import message_class

    return message_class("rosgraph_msgs/msg/Clock")(clock=c.time_to_msg(t_ns))


def run_episode(config: EpisodeConfig, writer: LogWriter | None = None,
                progress: Callable[[float], None] | None = None,
                scene_file: Path | None = None, model_data: bytes | None = None) -> EpisodeResult:
    """Run (and record, given a writer) one episode; ``scene_file`` and ``model_data`` override
    ``config.scene`` and ``config.model`` (resimulation uses what the log carries)."""
    wall_start = time.perf_counter()
    scene_path = scene_file or resolve_scene(config.scene)
    scene = load_scene(scene_path)
    targets = target_footprints(scene, config.target)
    start_rng, odom_rng, depth_rng = (np.random.default_rng(s)
                                      for s in _seeds(config.seed)[:3])
    space = free_space(scene, config.robot.radius_m)
    start = sample_start(space, targets, start_rng, config.min_start_distance_m,
                         config.success_radius_m)
    # pybullet (the sim extra) only where the simulator runs: replays rebuild brains from here.
    from recorders.sim.world import SimWorld

    world = SimWorld(scene, config.camera, depth_rng)
    try:
        result = _loop(config, scene, scene_path, targets, start, world, writer, progress,
                       odom_rng, wall_start, model_data)
    finally:
        world.close()
    result.shortest_path_m = shortest_path_length(space, start.x, start.y, targets,
                                                  config.success_radius_m)
    if writer is not None:
        writer.add_metadata(EPISODE_METADATA, result.metadata())
    return result


def _loop(config: EpisodeConfig, scene: Scene, scene_path: Path, targets: list[Rect],
          start: PlanarPose, world: SimWorld, writer: LogWriter | None,
          progress: Callable[[float], None] | None, odom_rng: np.random.Generator,
          wall_start: float, model_data: bytes | None) -> EpisodeResult:
    from recorders.sim.world import instance_table

    classes = instance_table(world.instances)
    target_ids = {i for i, cls in classes.items() if cls == config.target}
    if model_data is None or config.strategy not in USES_MODEL:
        model_data = model_bytes(config)
    brain = episode_brain(config, classes, load_model_bytes(model_data, config.model), scene)
    robot = Robot(config.robot, start, scene.obstacles(), odom_rng)
    intrinsics = config.camera.intrinsics
    stages = _Stages()
    messages = 0

    def record(topic: str, message: Any, t_ns: int) -> None:
        nonlocal messages
        messages += 1
        if writer is not None:
            stages.timed("record", partial(writer.write, topic, message, t_ns))

    if writer is not None:
        writer.attach(Attachment(AttachmentKind.SCENE.file_name, AttachmentKind.SCENE.media_type,
                                 scene_path.read_bytes()))
        writer.attach(Attachment(AttachmentKind.CONFIG.file_name, AttachmentKind.CONFIG.media_type,
                                 config.to_json().encode()))
        model_hash = ""
        if model_data is not None:
            writer.attach(Attachment(AttachmentKind.SEMANTIC_MODEL.file_name,
                                     AttachmentKind.SEMANTIC_MODEL.media_type, model_data))
            model_hash = hashlib.sha256(model_data).hexdigest()
        writer.add_run_metadata(RunMetadata(
            seed=config.seed, target=config.target, strategy=config.strategy.value, source="sim",
            scene=scene.name, model_hash=model_hash,
            extra={"start": f"{start.x:.3f} {start.y:.3f} {start.yaw:.4f}"}))

    # Logs from before the TF tree named the camera "camera" and put ground truth in "map".
    camera_frame = TfFrame.CAMERA_OPTICAL if config.publish_tf else LEGACY_CAMERA_FRAME
    truth_frame = TfFrame.WORLD if config.publish_tf else TfFrame.MAP
    if config.publish_tf:
        record(Topic.TF_STATIC, static_tf(c.Pose.from_xy_yaw(start.x, start.y, start.yaw),
                                          config.camera.height_m, config.camera.pitch_rad,
                                          EPOCH_NS), EPOCH_NS)
    dt = 1.0 / config.control_rate_hz
    camera_every = round(config.control_rate_hz / config.camera_rate_hz)
    steps = round(config.max_time_s * config.control_rate_hz)
    trajectory: list[tuple[float, float, float]] = []
    frame: Frame | None = None
    target_visible = False
    seen = False
    decisions = frames = 0
    outcome, t_s = Outcome.TIMEOUT, 0.0
    for step in range(steps + 1):
        t_s = step * dt
        t_ns = EPOCH_NS + round(step * NS_PER_S / config.control_rate_hz)
        pose = robot.pose
        trajectory.append((t_s, pose.x, pose.y))
        inputs: list[tuple[str, Any]] = []
        if step % camera_every == 0:
            frame = stages.timed("render", partial(world.render, pose.x, pose.y, pose.yaw))
            target_visible = target_in_view(frame, target_ids, config.oracle.min_pixels)
            frames += 1
            inputs += [
                (Topic.CAMERA_INFO, c.camera_info_to_msg(intrinsics, t_ns, camera_frame)),
                (Topic.COLOR_IMAGE, c.image_to_msg(frame.rgb, c.ImageEncoding.RGB8, t_ns,
                                                   camera_frame)),
                (Topic.DEPTH_IMAGE, c.image_to_msg(frame.depth_mm, c.ImageEncoding.TYPE_16UC1,
                                                   t_ns, camera_frame)),
                (Topic.INSTANCES, c.image_to_msg(frame.instances, c.ImageEncoding.TYPE_16UC1,
                                                 t_ns, camera_frame)),
            ]
        odom_pose = c.Pose.from_xy_yaw(robot.odom.x, robot.odom.y, robot.odom.yaw)
        inputs.append((Topic.ODOM, c.odometry_to_msg(c.Odometry(t_ns, odom_pose, robot.velocity))))
        for topic, message in inputs:
            record(topic, message, t_ns)
        true_pose = c.Pose.from_xy_yaw(pose.x, pose.y, pose.yaw)
        record(Topic.GROUND_TRUTH_POSE, c.pose_stamped_to_msg(c.StampedPose(
            t_ns, truth_frame, true_pose)), t_ns)
        if config.publish_tf:
            record(Topic.GROUND_TRUTH_TF, ground_truth_tf(t_ns, true_pose), t_ns)
        record(Topic.CLOCK, clock_to_msg(t_ns), t_ns)
        command = c.Velocity()
        for topic, message in inputs:
            outputs = stages.timed("brain", partial(brain.on_message, topic, message, t_ns))
            for out_topic, out_message, out_time in outputs:
                record(out_topic, out_message, out_time)
                if out_topic == Topic.CMD_VEL:
                    command = c.twist_from_msg(out_message)
                elif out_topic == Topic.DECISION:
                    decisions += 1
        if any(d.class_name == config.target for d in brain.detections):
            seen = True
        near = min(r.distance_to_point(pose.x, pose.y) for r in targets) <= config.success_radius_m
        if near and target_visible:
            outcome = Outcome.SUCCESS
            break
        if step == steps:
            break
        stages.timed("physics", partial(robot.step, command, dt))
        if progress is not None:
            progress(t_s + dt)
    cause = FailureCause.NONE
    if outcome is Outcome.TIMEOUT:
        cause = FailureCause.SAW_TARGET_NOT_REACHED if seen else FailureCause.NEVER_SAW_TARGET
        recent = [p for p in trajectory if p[0] >= t_s - 30.0]
        if len(recent) > 1 and max(math.hypot(p[1] - recent[0][1], p[2] - recent[0][2])
                                   for p in recent) < 0.2:
            cause = FailureCause.STUCK
    return EpisodeResult(outcome=outcome, cause=cause, time_s=t_s,
                         path_length_m=robot.distance_travelled, start=start,
                         end=PlanarPose(robot.pose.x, robot.pose.y, robot.pose.yaw),
                         target_seen=seen, trajectory=trajectory, decisions=decisions,
                         frames=frames, messages=messages,
                         wall_s=time.perf_counter() - wall_start, stage_s=stages.seconds)
