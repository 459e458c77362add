"""Episode metrics from any sim log: success, time, path length, SPL, SoftSPL, distance to goal,
failure cause, the time from first sighting of the target to success, counts of decisions and
saved frames — computed from the ground truth in the log and its scene, not taken from what the
recorder said.

The first sighting is the log time of the first /detections message with a detection of the
target's class: what the robot's detector reported (every sim log has /detections), not the
first instance mask showing the target, which the detector may not have reported yet."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from objnav.episode import EpisodeConfig
from objnav.messages import Topic
from objnav.messages import convert as c
from objnav.world.errors import EpisodeError, SceneError
from objnav.world.reachability import free_space
from objnav.world.scene import Scene, parse_scene
from objnav.world.starts import target_footprints
from recorders.sim.paths import shortest_path_length, spl, wall_cells
from replay.errors import ReplayError
from replay.reader import LogReader


@dataclass(frozen=True)
class EpisodeMetrics:
    log: Path
    target: str
    success: bool
    time_s: float
    path_length_m: float
    shortest_path_m: float
    spl: float
    soft_spl: float
    distance_to_goal_m: float
    cause: str
    target_seen: bool
    decisions: int
    saved_frames: int
    # From the first sighting of the target to success (s); inf unless both happened.
    sighting_to_success_s: float = math.inf

    def to_json(self) -> dict[str, Any]:
        def num(v: float) -> float | None:
            return round(v, 4) if math.isfinite(v) else None

        return {"log": str(self.log), "target": self.target, "success": self.success,
                "time_s": num(self.time_s), "path_length_m": num(self.path_length_m),
                "shortest_path_m": num(self.shortest_path_m), "spl": num(self.spl),
                "soft_spl": num(self.soft_spl), "distance_to_goal_m": num(self.distance_to_goal_m),
                "failure_cause": self.cause, "target_seen": self.target_seen,
                "decisions": self.decisions, "saved_frames": self.saved_frames,
                "sighting_to_success_s": num(self.sighting_to_success_s)}


def sim_setup(reader: LogReader, path: Path) -> tuple[EpisodeConfig, Scene]:
    """The episode configuration and scene a sim log carries as attachments."""
    config_text, scene_text = reader.attachment("config.json"), reader.attachment("scene.toml")
    if config_text is None or scene_text is None:
        raise ReplayError(f"{path}: needs config.json and scene.toml attachments (a sim log)")
    try:
        return (EpisodeConfig.from_json(config_text.decode("utf-8")),
                parse_scene(scene_text.decode("utf-8"), Path(f"{path}#scene.toml")))
    except (EpisodeError, SceneError) as err:
        raise ReplayError(f"{path}: {err}") from None


def ground_truth_track(path: Path) -> list[tuple[float, float]]:
    """Where the robot was (x, y in the scene), from the log's ground-truth poses."""
    with LogReader(path) as reader:
        return [c.pose_stamped_from_msg(m.message).pose.position[:2]
                for m in reader.messages([Topic.GROUND_TRUTH_POSE])]


def evaluate_episode(path: Path) -> EpisodeMetrics:
    with LogReader(path) as reader:
        config, scene = sim_setup(reader, path)
        try:
            targets = target_footprints(scene, config.target)
        except (EpisodeError, SceneError) as err:
            raise ReplayError(f"{path}: {err}") from None
        poses = [c.pose_stamped_from_msg(m.message) for m in reader.messages([Topic.GROUND_TRUTH_POSE])]
        if not poses:
            raise ReplayError(f"{path}: no {Topic.GROUND_TRUTH_POSE} (evaluation needs ground truth)")
        counts = {t.topic: t.count for t in reader.topics()}
        target_ids = {i for i, cls in scene.instance_classes().items() if cls == config.target}
        first_sighting_ns = next(
            (m.log_time_ns for m in reader.messages([Topic.DETECTIONS])
             if any(d.class_name == config.target for d in c.detections_from_msg(m.message))),
            None)
        seen = first_sighting_ns is not None
        last_mask = None
        for m in reader.messages([Topic.INSTANCES], poses[-1].stamp_ns - 1_000_000_000):
            last_mask = c.image_from_msg(m.message)
    xy = np.array([p.pose.position[:2] for p in poses])
    travelled = float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0
    end_x, end_y = xy[-1]
    near = min(r.distance_to_point(end_x, end_y) for r in targets) <= config.success_radius_m
    in_view = last_mask is not None and any(
        np.count_nonzero(last_mask == i) >= config.oracle.min_pixels for i in target_ids)
    success = bool(near and in_view)
    space = free_space(scene, config.robot.radius_m)
    # Points behind a wall lie within the radius but never see the target: no goal.
    walls = wall_cells(scene, space)
    start_d = shortest_path_length(space, float(xy[0][0]), float(xy[0][1]), targets,
                                   config.success_radius_m, walls)
    end_d = shortest_path_length(space, float(end_x), float(end_y), targets,
                                 config.success_radius_m, walls)
    soft = 0.0
    if math.isfinite(start_d) and math.isfinite(end_d) and start_d > 0:
        progress = max(0.0, 1.0 - end_d / start_d)
        soft = progress * start_d / max(travelled, start_d)
    elif start_d == 0:
        soft = 1.0
    time_s = (poses[-1].stamp_ns - poses[0].stamp_ns) / 1e9
    if success:
        cause = ""
    elif not seen:
        cause = "never saw the target"
    else:
        cause = "saw the target but did not reach it"
    recent = xy[[i for i, p in enumerate(poses) if (poses[-1].stamp_ns - p.stamp_ns) / 1e9 <= 30]]
    if not success and len(recent) > 1 and np.max(np.hypot(*(recent - recent[0]).T)) < 0.2:
        cause = "stuck"
    sighting = math.inf
    if success and first_sighting_ns is not None:
        sighting = max(0.0, (poses[-1].stamp_ns - first_sighting_ns) / 1e9)
    return EpisodeMetrics(path, config.target, success, time_s, travelled, start_d,
                          spl(success, start_d, travelled), soft, end_d, cause, seen,
                          counts.get(Topic.DECISION, 0), counts.get(Topic.CORPUS_FRAME, 0),
                          sighting)
