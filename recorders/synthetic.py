"""A synthetic run: every topic of the contract, made up but consistent, for demos and tests.

A robot drives a circle in a room; the camera sees a textured scene that scrolls with the
robot's heading, depth is a set of planes, two objects sit in view. It exercises the log
layer with the shapes and rates of a real run until the simulator records real ones.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from objnav.messages import Topic
from objnav.messages import convert as c
from recorders.logwriter import Attachment, AttachmentKind, LogWriter, RunMetadata

NS_PER_S = 1_000_000_000
# Log times of synthetic runs start here unless the run is paced in real time.
EPOCH_NS = 1_700_000_000 * NS_PER_S


@dataclass(frozen=True)
class SyntheticConfig:
    duration_s: float = 5.0
    camera_rate_hz: float = 10.0
    odom_rate_hz: float = 30.0
    width: int = 320
    height: int = 240
    hfov_rad: float = math.pi / 3
    seed: int = 0
    target: str = "cup"
    radius_m: float = 1.5
    speed_mps: float = 0.2


@dataclass(frozen=True)
class Frame:
    rgb: npt.NDArray[np.uint8]
    depth_mm: npt.NDArray[np.uint16]
    instances: npt.NDArray[np.uint16]


class SceneTexture:
    """A panorama of the room; frames are windows into it chosen by the robot's heading."""

    def __init__(self, width: int, height: int, rng: np.random.Generator) -> None:
        self.width = width
        self.height = height
        self.pano_width = width * 6
        xs = np.arange(self.pano_width)[None, :]
        ys = np.arange(height)[:, None]
        base = np.zeros((height, self.pano_width, 3), dtype=np.float64)
        for channel in range(3):
            phase = rng.uniform(0, 2 * np.pi, size=3)
            base[:, :, channel] = (
                110
                + 40 * np.sin(xs / rng.uniform(20, 60) + phase[0])
                + 30 * np.cos(ys / rng.uniform(15, 40) + phase[1])
                + 20 * np.sin((xs + ys) / rng.uniform(8, 20) + phase[2])
            )
        for _ in range(40):  # furniture-like blocks with flat colours
            x0 = int(rng.integers(0, self.pano_width))
            y0 = int(rng.integers(height // 3, height))
            w = int(rng.integers(1, width // 3 + 2))
            h = int(rng.integers(1, height // 4 + 2))
            base[y0:y0 + h, x0:x0 + w, :] = rng.uniform(30, 230, size=3)
        base += rng.normal(0.0, 2.0, size=base.shape)  # sensor noise
        self.rgb = np.clip(base, 0, 255).astype(np.uint8)
        floor = np.linspace(0.8, 4.0, height)[:, None] * np.ones((1, self.pano_width))
        wall = 3.0 + 0.8 * np.sin(np.arange(self.pano_width) / 90.0)[None, :]
        self.depth_m = np.minimum(floor[::-1], wall)
        self.object_size = (max(2, width // 8), max(2, height // 8))
        self.objects = [(1, int(rng.integers(0, self.pano_width - self.object_size[0]))),
                        (2, int(rng.integers(0, self.pano_width - self.object_size[0])))]

    def frame(self, yaw: float) -> Frame:
        shift = int((yaw % (2 * math.pi)) / (2 * math.pi) * self.pano_width)
        columns = (np.arange(self.width) + shift) % self.pano_width
        rgb = np.ascontiguousarray(self.rgb[:, columns])
        depth = c.depth_to_millimetres(self.depth_m[:, columns], 0.05, 10.0)
        instances = np.zeros((self.height, self.width), dtype=np.uint16)
        object_w, object_h = self.object_size
        for instance_id, x in self.objects:
            local = (x - shift) % self.pano_width
            if local < self.width - object_w:
                y0 = self.height // 2
                instances[y0:y0 + object_h, local:local + object_w] = instance_id
        return Frame(rgb, depth, instances)


Box = tuple[float, float, float, float]


def _instance_boxes(instances: npt.NDArray[np.uint16]) -> list[tuple[int, Box]]:
    boxes: list[tuple[int, Box]] = []
    for instance_id in sorted(int(i) for i in np.unique(instances) if i != 0):
        ys, xs = np.nonzero(instances == instance_id)
        boxes.append((instance_id, (float(xs.min()), float(ys.min()),
                                    float(xs.max() + 1), float(ys.max() + 1))))
    return boxes


CLASS_OF_INSTANCE = {1: "cup", 2: "chair"}


def synthetic_messages(config: SyntheticConfig,
                       clock_ns: int = EPOCH_NS) -> Iterator[tuple[str, Any, int]]:
    """``(topic, message, log_time_ns)`` of a synthetic run, in log-time order."""
    rng = np.random.default_rng(config.seed)
    texture = SceneTexture(config.width, config.height, rng)
    intrinsics = c.Intrinsics.from_horizontal_fov(config.width, config.height, config.hfov_rad)
    odom_period = NS_PER_S / config.odom_rate_hz
    camera_every = max(1, round(config.odom_rate_hz / config.camera_rate_hz))
    steps = int(config.duration_s * config.odom_rate_hz)
    omega = config.speed_mps / config.radius_m
    drift = rng.normal(0.0, 0.002, size=2)
    decision_seq = 0
    grid = np.full((40, 40), -1, dtype=np.int8)
    for step in range(steps):
        t_ns = clock_ns + round(step * odom_period)
        t_s = step / config.odom_rate_hz
        yaw = omega * t_s
        truth = c.Pose.from_xy_yaw(config.radius_m * math.sin(yaw),
                                   config.radius_m * (1 - math.cos(yaw)), yaw)
        odom_pose = c.Pose.from_xy_yaw(truth.position[0] * (1 + drift[0]),
                                       truth.position[1] * (1 + drift[1]), yaw)
        velocity = c.Velocity(config.speed_mps, omega)
        yield Topic.ODOM, c.odometry_to_msg(c.Odometry(t_ns, odom_pose, velocity)), t_ns
        yield (Topic.GROUND_TRUTH_POSE,
               c.pose_stamped_to_msg(c.StampedPose(t_ns, "map", truth)), t_ns)
        yield Topic.CMD_VEL, c.twist_to_msg(velocity), t_ns
        if step % camera_every:
            continue
        frame = texture.frame(yaw)
        yield Topic.CAMERA_INFO, c.camera_info_to_msg(intrinsics, t_ns, "camera"), t_ns
        yield Topic.COLOR_IMAGE, c.image_to_msg(frame.rgb, c.ImageEncoding.RGB8, t_ns, "camera"), t_ns
        yield (Topic.DEPTH_IMAGE,
               c.image_to_msg(frame.depth_mm, c.ImageEncoding.TYPE_16UC1, t_ns, "camera"), t_ns)
        yield (Topic.INSTANCES,
               c.image_to_msg(frame.instances, c.ImageEncoding.TYPE_16UC1, t_ns, "camera"), t_ns)
        detections = [c.Detection(CLASS_OF_INSTANCE[i], 1.0, box, str(i))
                      for i, box in _instance_boxes(frame.instances)]
        yield Topic.DETECTIONS, c.detections_to_msg(detections, t_ns, "camera"), t_ns
        yield Topic.SLAM_POSE, c.pose_stamped_to_msg(c.StampedPose(t_ns, "map", odom_pose)), t_ns
        cx = 20 + int(truth.position[0] / 0.1)
        cy = 20 + int(truth.position[1] / 0.1)
        grid[max(0, cy - 3):cy + 4, max(0, cx - 3):cx + 4] = 0
        yield (Topic.MAP, c.grid_to_msg(c.Grid(t_ns, "map", 0.1,
                                               c.Pose.from_xy_yaw(-2.0, -2.0, 0.0), grid.copy())),
               t_ns)
        goal = c.Pose.from_xy_yaw(truth.position[0] + 1.0, truth.position[1], yaw)
        yield Topic.PLAN, c.path_to_msg(t_ns, "map", [truth, goal]), t_ns
        candidates = tuple(
            c.Candidate(d.class_name, 1.0 if d.class_name == config.target else 0.4,
                        1.0 if d.class_name == config.target else 0.3, 1.0,
                        instance_id=int(d.instance_id))
            for d in detections
        )
        target_seen = any(d.class_name == config.target for d in detections)
        decision = c.Decision(
            stamp_ns=t_ns, sequence=decision_seq,
            mode=c.DecisionMode.APPROACH_TARGET if target_seen else c.DecisionMode.RANDOM,
            strategy="synthetic", target=config.target,
            chosen_class=config.target if target_seen else "",
            chosen_score=1.0 if target_seen else 0.0,
            candidates=candidates, goal=goal,
            reason="target in view" if target_seen else "nothing related in view",
        )
        decision_seq += 1
        yield Topic.DECISION, c.decision_to_msg(decision), t_ns
        if step % (camera_every * 10) == 0:
            saved = c.CorpusFrame(t_ns, t_ns, "synthetic turn", omega * 5.0, 5.0, "office",
                                  tuple(detections))
            yield Topic.CORPUS_FRAME, c.corpus_frame_to_msg(saved), t_ns


def record_synthetic(writer: LogWriter, config: SyntheticConfig, *, realtime: bool = False) -> int:
    """Write a synthetic run to ``writer``; returns the number of messages written.

    ``realtime`` paces the run on the wall clock and stamps it with wall-clock time, as a live
    recorder would.
    """
    start_wall = time.time_ns() if realtime else EPOCH_NS
    start_mono = time.monotonic_ns()
    writer.attach(Attachment(AttachmentKind.CONFIG.file_name, AttachmentKind.CONFIG.media_type,
                             json.dumps(asdict(config), sort_keys=True, indent=2).encode()))
    writer.add_run_metadata(RunMetadata(seed=config.seed, target=config.target,
                                        strategy="synthetic", source="synthetic"))
    count = 0
    for topic, message, log_time in synthetic_messages(config, start_wall):
        if realtime:
            wait_ns = (log_time - start_wall) - (time.monotonic_ns() - start_mono)
            if wait_ns > 0:
                time.sleep(wait_ns / NS_PER_S)
        writer.write(topic, message, log_time)
        count += 1
    return count
