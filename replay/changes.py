"""What a what-if replay changes (``Changes``: the strategy, target, model, dotted settings, a
real run's detector and camera mount) and the configuration a replayed brain is built from with
them applied: a sim log's episode configuration (``sim_config``, from its config.json), a real
run's (``real_config``)."""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from objnav.brain import Brain
from objnav.episode import EpisodeConfig
from objnav.errors import ObjnavError
from objnav.messages import Topic
from objnav.policy import Strategy
from objnav.world.errors import EpisodeError
from replay.errors import ReplayError
from replay.reader import LogReader
from replay.realrun import (
    NODE_SETTINGS,
    REALRUN_ATTACHMENT,
    DetectionSource,
    MountSource,
    RealRunConfig,
    choose_mount,
    node_configs,
    still_odometry,
)
from replay.settings import apply_setting

log = logging.getLogger("replay")


@dataclass(frozen=True)
class Changes:
    """What a what-if replay changes: the strategy, and dotted settings of the episode config
    (``oracle.min_pixels=50``, ``robot.max_linear_mps=0.2``, ``target=keyboard``). The target
    and a semantic model apply to every log; the detector, the camera mount and the ground
    plane to imported real runs (a sim log's brain has the oracle and the simulated mount)."""

    strategy: Strategy | None = None
    settings: tuple[tuple[str, str], ...] = ()
    model: str | None = None  # a model name or file instead of the logged one
    target: str | None = None
    detections: DetectionSource | None = None
    weights: str | None = None
    camera_height_m: float | None = None
    camera_pitch_rad: float | None = None
    ground_plane: bool | None = None

    @property
    def empty(self) -> bool:
        return not self.describe()

    @property
    def real_run_only(self) -> list[str]:
        """The flags given that only apply to real runs."""
        flags = {"--detector": self.detections, "--weights": self.weights,
                 "--camera-height": self.camera_height_m, "--camera-pitch": self.camera_pitch_rad,
                 "--ground-plane": self.ground_plane}
        return [flag for flag, value in flags.items() if value is not None]

    def describe(self) -> dict[str, str]:
        described = {key: value for key, value in self.settings}
        named = {"strategy": self.strategy, "model": self.model, "target": self.target,
                 "detections": self.detections, "weights": self.weights,
                 "camera_height_m": self.camera_height_m, "camera_pitch_rad": self.camera_pitch_rad,
                 "ground_plane": self.ground_plane}
        for key, value in named.items():
            if value is not None:
                described[key] = value.value if isinstance(value, Enum) else str(value)
        return described


def sim_config(reader: LogReader, changes: Changes | None = None) -> EpisodeConfig:
    text = reader.attachment("config.json")
    if text is None:
        raise ReplayError(f"{reader.path}: no config.json attachment, so the brain cannot be "
                          "rebuilt (was it recorded by objnav record sim?)")
    try:
        config = EpisodeConfig.from_json(text.decode("utf-8"))
    except EpisodeError as err:
        raise ReplayError(f"{reader.path}: config.json: {err}") from None
    if changes is not None:
        if changes.real_run_only:
            raise ReplayError(f"{reader.path}: {', '.join(changes.real_run_only)} apply to "
                              "imported real runs; a sim log's brain has the oracle detector and "
                              "the simulated camera mount")
        if changes.strategy is not None:
            config = dataclasses.replace(config, strategy=changes.strategy)
        settings = [(k, v) for k, v in changes.settings if not node_setting(k)]
        if changes.target is not None:
            settings.insert(0, ("target", changes.target))
        for key, value in settings:
            try:
                config = apply_setting(config, key, value, known_extra=NODE_SETTINGS)
            except EpisodeError as err:
                raise ReplayError(f"--set {key}={value}: {err}") from None
    return config


def node_setting(key: str) -> bool:
    """A setting of the SLAM or mapping node (slam.KEY, mapping.KEY), which configure the
    brain rather than the episode."""
    return key.partition(".")[0] in NODE_SETTINGS


def with_node_settings(brain: Brain, changes: Changes | None, origin: Path) -> Brain:
    """A sim log's brain with the SLAM and mapping settings of ``changes`` applied."""
    settings = [(k, v) for k, v in (changes.settings if changes else ()) if node_setting(k)]
    if not settings:
        return brain
    nodes: dict[str, Any] = {"slam": brain.config.slam, "mapping": brain.config.mapping}
    for key, value in settings:
        node, _, rest = key.partition(".")
        if nodes[node] is None:
            raise ReplayError(f"--set {key}: {origin} was recorded without the {node} node")
        try:
            nodes[node] = apply_setting(nodes[node], rest, value, key)
        except ObjnavError as err:
            raise ReplayError(f"--set {key}={value}: {err}") from None
    return Brain(brain.detector, brain.policy, dataclasses.replace(
        brain.config, slam=nodes["slam"], mapping=nodes["mapping"]))


def real_config(reader: LogReader, changes: Changes) -> RealRunConfig:
    """A real run's brain configuration: the one a replay of it recorded (``realrun.json``),
    else built from the log (target and seed from its run metadata, the mount from TF) and the
    flags; ``changes`` apply on top."""
    present = {t.topic for t in reader.topics()}
    text = reader.attachment(REALRUN_ATTACHMENT)
    weights = changes.weights
    detections = changes.detections
    if weights is not None and detections is None:
        detections = DetectionSource.TORCHSCRIPT  # as objnav detect: the default learned kind
    if detections is DetectionSource.LOGGED and Topic.DETECTIONS not in present:
        raise ReplayError(f"{reader.path}: no {Topic.DETECTIONS} to take detections from")
    if text is not None:
        config = RealRunConfig.from_json(text.decode("utf-8"), f"{reader.path}#{REALRUN_ATTACHMENT}")
        updates: dict[str, Any] = {}
        if changes.strategy is not None:
            updates["strategy"] = changes.strategy
        if changes.target is not None:
            updates["target"] = changes.target
        if changes.model is not None:
            updates["model"] = changes.model
        if detections is not None:
            updates.update(detections=detections, weights=weights or "", weights_sha256="")
        if changes.camera_height_m is not None or changes.camera_pitch_rad is not None:
            updates.update(camera_height_m=changes.camera_height_m or 0.0,
                           camera_pitch_rad=changes.camera_pitch_rad or 0.0,
                           mount=MountSource.FLAGS, mount_matrix=())
        if changes.ground_plane is not None:
            updates["ground_plane"] = changes.ground_plane
        config = dataclasses.replace(config, **updates)
    else:
        run = reader.run_metadata()
        target = changes.target if changes.target is not None else (run.target if run else "")
        if not target:
            raise ReplayError(f"{reader.path}: no config.json (not a sim log), so it replays as "
                              "a real run, and its run metadata names no navigation target; "
                              "give --target CLASS")
        odometry = Topic.ODOM in present and not still_odometry(reader)
        mount = choose_mount(reader, changes.camera_height_m, changes.camera_pitch_rad,
                             odometry=odometry)
        if mount.note:
            log.info("%s: camera mount from TF: %s", reader.path, mount.note)
        if detections is None:
            detections = (DetectionSource.LOGGED if Topic.DETECTIONS in present
                          else DetectionSource.NONE)
        config = RealRunConfig(
            target=target, strategy=changes.strategy or Strategy.SEMANTIC,
            model=changes.model or "default", seed=run.seed if run else 0, detections=detections,
            weights=weights or "", camera_height_m=mount.height_m, camera_pitch_rad=mount.pitch_rad,
            mount=mount.source, ground_plane=bool(changes.ground_plane),
            odometry=odometry, mount_matrix=mount.matrix)
    node_settings = list(config.node_settings)
    for key, value in changes.settings:
        if node_setting(key):
            node_settings.append((key, value))
        else:
            config = apply_setting(config, key, value, known_extra=NODE_SETTINGS)
    if len(node_settings) > len(config.node_settings):
        config = dataclasses.replace(config, node_settings=tuple(node_settings))
        try:
            node_configs(config)  # a bad key or value is refused here, naming the setting
        except ObjnavError as err:
            raise ReplayError(f"--set: {err}") from None
    return config
