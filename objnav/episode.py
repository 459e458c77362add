"""The brain of an episode, assembled in one place for the simulator, replay and resimulation
alike: the run's configuration (``EpisodeConfig``, the config.json of a sim log), the split of its
one seed per consumer, its semantic model (from a name, or from the bytes a log carries) and the
factory ``episode_brain``. A real run's brain is assembled from its own configuration
(``replay.realrun``) with the same parts.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from objnav.brain import Brain, BrainConfig
from objnav.mapping import MappingConfig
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
from objnav.policy.base import DEFAULT_SEARCH, SearchRevision
from objnav.policy.frontier import FrontierWeights
from objnav.policy.random_move import RandomMoveWeights
from objnav.policy.semantic_search import SemanticWeights
from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel
from objnav.semantic.paper import resolve_model
from objnav.slam import LATEST_SLAM, SlamConfig, SlamRevision
from objnav.world.camera import CameraConfig
from objnav.world.errors import EpisodeError
from objnav.world.reachability import free_space, rasterise
from objnav.world.robot import RobotConfig
from objnav.world.scene import Scene, load_scene, resolve_scene
from objnav.world.starts import sample_start, target_footprints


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
    # How the strategies search and approach the target (objnav.policy.base.SearchRevision).
    search_revision: SearchRevision = DEFAULT_SEARCH
    # How semantic-frontier scores its goals (--set frontier.room_weight=1.0 and the like).
    frontier: FrontierWeights = field(default_factory=FrontierWeights)
    # How the decision node (semantic) chooses and moves at random (--set
    # semantic.min_relatedness=0.2, --set semantic.random_move.open_min_m2=1 and the like).
    semantic: SemanticWeights = field(default_factory=SemanticWeights)
    # The TF tree (/tf, /tf_static, /ground_truth/tf, REP 105 frame names) and the detections
    # drawn for Foxglove (/detections/annotations).
    publish_tf: bool = True
    annotate_detections: bool = True
    # Whether the policy localises on the SLAM pose and plans on the map's grid (True, what the
    # paper's robot does) or on the wheel odometry and a grid it grows from depth (False, for
    # comparison: record sim --set policy_on_map=false).
    policy_on_map: bool = True
    # The map's grid without the stray blocks that octree cubes just outside a redraw window
    # painted (MappingConfig.exact_redraw); off for logs recorded before it.
    exact_map_redraw: bool = True
    # The map's grid drawn from a band volume ray-cast in numpy, not read back from the octree's
    # leaves (MappingConfig.band_volume: a fraction of the brain's cost); off for logs
    # recorded before it.
    map_band_volume: bool = True
    # The SLAM's settings (objnav.slam.SlamRevision): new recordings the latest.
    slam_revision: SlamRevision = LATEST_SLAM

    def __post_init__(self) -> None:
        if not 0 <= self.seed < 2**32:
            raise EpisodeError(f"the seed must be in 0..{2**32 - 1}, got {self.seed}")
        if self.max_time_s <= 0:
            raise EpisodeError(f"max time must be positive, got {self.max_time_s}")
        if self.camera_rate_hz <= 0 or self.control_rate_hz <= 0:
            raise EpisodeError("rates must be positive")
        ratio = self.control_rate_hz / self.camera_rate_hz
        if self.mapping and self.localisation is not Localisation.SLAM:
            raise EpisodeError("mapping needs localisation slam (the map is built on its keyframes)")
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise EpisodeError(f"the control rate ({self.control_rate_hz} Hz) must be a multiple of "
                           f"the camera rate ({self.camera_rate_hz} Hz)")

    @classmethod
    def from_json(cls, text: str) -> EpisodeConfig:
        """The configuration ``to_json`` wrote (the config.json attachment of a sim log)."""
        try:
            values = json.loads(text)
            camera = CameraConfig(**values.pop("camera"))
            robot = RobotConfig(**values.pop("robot"))
            oracle = OracleConfig(**values.pop("oracle"))
            # Logs from before the weights were settings scored with these defaults.
            frontier_values = values.pop("frontier", {})
            # Logs from before the objects' room weight scored without it, whatever the default.
            frontier_values.setdefault("object_room_weight", 0.0)
            frontier_values.setdefault("looked_from_m", 0.0)
            frontier_values.setdefault("unseen_room_prior", False)
            frontier_values.setdefault("near_by_walk", False)
            # The room weight was 0.5 then (every log with the group has it).
            frontier_values.setdefault("room_weight", 0.5)
            frontier = FrontierWeights(**frontier_values)
            # Logs from before the decision node's weights were settings ran these defaults.
            semantic_values = values.pop("semantic", {})
            random_move = RandomMoveWeights(**semantic_values.pop("random_move", {}))
            semantic = SemanticWeights(**semantic_values, random_move=random_move)
            strategy = Strategy(values.pop("strategy"))
            # Logs from before localisation and mapping existed ran on the wheel odometry.
            localisation = Localisation(values.pop("localisation", Localisation.ODOMETRY.value))
            # Their strategies searched as before the search revisions.
            values["search_revision"] = SearchRevision(
                values.get("search_revision", SearchRevision.ORIGINAL))
            values.setdefault("mapping", False)
            # Nor had they a TF tree or annotations; their camera frame was "camera".
            values.setdefault("publish_tf", False)
            values.setdefault("annotate_detections", False)
            # Nor did their policy use the SLAM pose and the map.
            values.setdefault("policy_on_map", False)
            values.setdefault("exact_map_redraw", False)
            values.setdefault("map_band_volume", False)
            values["slam_revision"] = SlamRevision(
                values.get("slam_revision", SlamRevision.ORIGINAL))
            return cls(**values, strategy=strategy, localisation=localisation, camera=camera,
                       robot=robot, oracle=oracle, frontier=frontier, semantic=semantic)
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            raise EpisodeError(f"not an episode configuration: {err}") from None

    def to_json(self) -> str:
        def plain(value: Any) -> Any:
            if isinstance(value, dict):
                return {k: plain(v) for k, v in sorted(value.items())}
            if isinstance(value, list | tuple):
                return [plain(v) for v in value]
            return value.value if isinstance(value, StrEnum) else value
        return json.dumps(plain(asdict(self)), indent=2, sort_keys=True)


def episode_seeds(seed: int) -> list[np.random.SeedSequence]:
    """The episode's seed split per consumer: start, odometry, depth noise, detector, policy."""
    return list(np.random.SeedSequence(seed).spawn(5))


def model_bytes(config: EpisodeConfig) -> bytes | None:
    """The model file the episode's strategy uses (attached to its log), or None."""
    if config.strategy not in USES_MODEL:
        return None
    try:
        return resolve_model(config.model).read_bytes()
    except (SemanticError, OSError) as err:
        raise EpisodeError(f"model {config.model!r}: {err}") from None


def load_model_bytes(data: bytes | None, origin: str) -> SemanticModel | None:
    if data is None:
        return None
    try:
        return SemanticModel.from_json(json.loads(data.decode("utf-8")), origin)
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise EpisodeError(f"{origin}: not JSON: {err}") from None


def ground_truth(config: EpisodeConfig, scene: Scene) -> GroundTruth:
    """What the oracle strategy knows: the episode's start pose (drawn as run_episode draws it),
    the true free space and the target footprints, all in the scene's frame."""
    space = free_space(scene, config.robot.radius_m)
    targets = target_footprints(scene, config.target)
    start = sample_start(space, targets, np.random.default_rng(episode_seeds(config.seed)[0]),
                         config.min_start_distance_m, config.success_radius_m,
                         f"{scene.source or scene.name}: {config.target}: ")
    return GroundTruth(start=(start.x, start.y, start.yaw), free=space.free, origin=space.origin,
                       resolution=space.resolution,
                       targets=tuple((r.cx, r.cy, r.sx, r.sy, r.yaw) for r in targets),
                       success_radius_m=config.success_radius_m,
                       obstacles=rasterise(scene.obstacles(), space.origin, space.free.shape,
                                           space.resolution),
                       walls=rasterise([w.rect for w in scene.walls()], space.origin,
                                       space.free.shape, space.resolution))


def episode_brain(config: EpisodeConfig, instance_classes: dict[int, str] | None,
                  model: SemanticModel | bytes | None = None, scene: Scene | None = None) -> Brain:
    """The brain of an episode, as built live and as rebuilt for replay; without an instance
    table it has no detector and reads /detections (policy-only replay). The semantic model is
    given loaded or as its file's bytes (as a log carries it). Strategies given the ground truth
    read it from ``scene`` (by default the scene ``config`` names)."""
    if isinstance(model, bytes):
        model = load_model_bytes(model, config.model)
    detector_seed, policy_seed = episode_seeds(config.seed)[3:]
    detector = None if instance_classes is None else OracleDetector(
        instance_classes, config.oracle,
        seed=int(np.random.default_rng(detector_seed).integers(2**31)))
    if config.strategy in USES_MODEL and model is None:
        raise EpisodeError(f"strategy {config.strategy.value} needs a semantic model")
    truth = None
    if config.strategy in USES_GROUND_TRUTH:
        truth = ground_truth(config, scene or load_scene(resolve_scene(config.scene)))
    try:
        policy = make_policy(config.strategy, PolicyConfig(
            target=config.target, model=model, ground_truth=truth,
            max_linear_mps=config.robot.max_linear_mps,
            max_angular_rps=config.robot.max_angular_rps, robot_radius_m=config.robot.radius_m,
            search_revision=config.search_revision, frontier_weights=config.frontier,
            semantic_weights=config.semantic),
            np.random.default_rng(policy_seed))
    except PolicyError as err:
        raise EpisodeError(f"strategy {config.strategy.value}: {err}") from None
    slam = (SlamConfig.simulated(config.slam_revision, camera_height_m=config.camera.height_m,
                                 camera_pitch_rad=config.camera.pitch_rad)
            if config.localisation is Localisation.SLAM else None)
    # The simulated robot maps its lost frames' keyframes on the wheel odometry, as it always
    # has (so logs recorded before the setting existed replay identical).
    mapping = (MappingConfig(max_range_m=min(MappingConfig.max_range_m, config.camera.far_m),
                             robot_radius_m=config.robot.radius_m, lost_keyframes=True,
                             exact_redraw=config.exact_map_redraw,
                             band_volume=config.map_band_volume)
               if config.mapping else None)
    return Brain(detector, policy, BrainConfig(camera_height_m=config.camera.height_m,
                                               camera_pitch_rad=config.camera.pitch_rad,
                                               robot_radius_m=config.robot.radius_m,
                                               slam=slam, mapping=mapping,
                                               publish_tf=config.publish_tf,
                                               annotate_detections=config.annotate_detections,
                                               policy_on_map=config.policy_on_map))
