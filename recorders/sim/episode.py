"""The closed loop: the simulator renders, the brain decides, the robot moves; all recorded.

Each control step at time t: camera topics (on camera ticks), odometry and ground truth are
published at t; the brain's outputs are logged at t; the success test runs; then the robot
executes /cmd_vel for one step. Randomness comes from one seed, split per consumer
(``objnav.episode.episode_seeds``); the brain is the one ``objnav.episode`` assembles.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from objnav.episode import EpisodeConfig, episode_brain, episode_seeds, load_model_bytes, model_bytes
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.messages.frames import LEGACY_CAMERA_FRAME
from objnav.messages.frames import Frame as TfFrame
from objnav.policy import USES_MODEL
from objnav.tf import ground_truth_tf, static_tf
from objnav.world.geometry import Rect
from objnav.world.reachability import free_space
from objnav.world.robot import PlanarPose
from objnav.world.scene import Scene, load_scene, resolve_scene
from objnav.world.starts import sample_start, target_footprints
from recorders.logwriter import Attachment, AttachmentKind, LogWriter, RunMetadata
from recorders.sim.paths import shortest_path_length, spl, wall_cells
from recorders.sim.robot import Robot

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
    # The same in CPU seconds of this process (all its threads): what each stage costs whatever
    # else the machine runs meanwhile; cpu_s is the whole episode's.
    cpu_s: float = 0.0
    stage_cpu_s: dict[str, float] = field(default_factory=dict)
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


def target_in_view(frame: Frame, target_ids: set[int], min_pixels: int) -> bool:
    counts = np.bincount(frame.instances.reshape(-1))
    return any(i < len(counts) and counts[i] >= min_pixels for i in target_ids)


STAGES = ("render", "brain", "record", "physics")


class _Stages:
    """Wall and CPU seconds spent in each stage of the loop."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = dict.fromkeys(STAGES, 0.0)
        self.cpu_seconds: dict[str, float] = dict.fromkeys(STAGES, 0.0)

    def timed(self, stage: str, action: Callable[[], T]) -> T:
        start, start_cpu = time.perf_counter(), time.process_time()
        result = action()
        self.cpu_seconds[stage] += time.process_time() - start_cpu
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
    wall_start, cpu_start = time.perf_counter(), time.process_time()
    scene_path = scene_file or resolve_scene(config.scene)
    scene = load_scene(scene_path)
    targets = target_footprints(scene, config.target)
    start_rng, odom_rng, depth_rng = (np.random.default_rng(s)
                                      for s in episode_seeds(config.seed)[:3])
    space = free_space(scene, config.robot.radius_m)
    start = sample_start(space, targets, start_rng, config.min_start_distance_m,
                         config.success_radius_m,
                         f"{scene.source or scene.name}: {config.target}: ")
    # pybullet (the sim extra) only where the simulator runs: replays rebuild brains from here.
    from recorders.sim.world import SimWorld

    world = SimWorld(scene, config.camera, depth_rng)
    try:
        result = _loop(config, scene, scene_path, targets, start, world, writer, progress,
                       odom_rng, wall_start, model_data)
        result.cpu_s = time.process_time() - cpu_start
    finally:
        world.close()
    result.shortest_path_m = shortest_path_length(space, start.x, start.y, targets,
                                                  config.success_radius_m, wall_cells(scene, space))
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
                         wall_s=time.perf_counter() - wall_start, stage_s=stages.seconds,
                         stage_cpu_s=stages.cpu_seconds)
