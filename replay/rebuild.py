"""Rebuilding the brain from a log alone: a sim log's from its ``config.json`` and ``scene.toml``
(through ``objnav.episode``, as the simulator builds it), an imported real run's through
``replay.realrun``; which logged topics feed it, and how (``Feeder``)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from objnav.brain import Brain
from objnav.episode import EpisodeConfig, episode_brain, load_model_bytes
from objnav.messages import Role, Topic, topics_with_role
from objnav.perception.oracle import OracleDetector
from objnav.policy import USES_MODEL, Strategy
from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel
from objnav.semantic.paper import resolve_model
from objnav.world.errors import EpisodeError, SceneError
from objnav.world.scene import Scene, parse_scene
from replay import realrun
from replay.changes import Changes, node_setting, real_config, sim_config, with_node_settings
from replay.errors import ReplayError
from replay.modes import Nodes
from replay.reader import LogMessage, LogReader
from replay.realrun import (
    REAL_INPUTS,
    RealRunConfig,
    RealRunFeeder,
    real_brain,
)

MODEL_ATTACHMENT = "semantic_model.json"


REQUIRED_INPUTS = (Topic.CAMERA_INFO, Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE, Topic.ODOM)


POLICY_INPUTS = (Topic.CAMERA_INFO, Topic.DEPTH_IMAGE, Topic.DETECTIONS, Topic.ODOM)


# Outputs of the perception, localisation and mapping nodes that a policy-only replay reads from
# the log instead of recomputing them (the last two where the run had them).
LOGGED_BY_POLICY_REPLAY = (Topic.DETECTIONS, Topic.SLAM_POSE, Topic.SLAM_STATUS, Topic.MAP)


def _sim_scene(reader: LogReader) -> Scene:
    scene_text = reader.attachment("scene.toml")
    if scene_text is None:
        raise ReplayError(f"{reader.path}: no scene.toml attachment (the oracle detector needs "
                          "the scene's instance table)")
    try:
        return parse_scene(scene_text.decode("utf-8"), Path(f"{reader.path}#scene.toml"))
    except SceneError as err:
        raise ReplayError(str(err)) from None


def rebuild_brain(reader: LogReader, changes: Changes | None = None,
                  nodes: Nodes = Nodes.ALL) -> tuple[Brain, EpisodeConfig]:
    """The brain of a sim log, as the live run built it (with ``changes`` applied)."""
    config = sim_config(reader, changes)
    model = replay_model(reader, config, changes)[0]
    if nodes is Nodes.POLICY:
        return with_node_settings(episode_brain(config, None, model), changes, reader.path), config
    scene = _sim_scene(reader)
    try:
        brain = episode_brain(config, scene.instance_classes(), model, scene)
        return with_node_settings(brain, changes, reader.path), config
    except EpisodeError as err:
        raise ReplayError(f"{reader.path}: {err}") from None


def _load_model(strategy: Strategy, name: str | None, reader: LogReader,
                origin_hint: str) -> tuple[SemanticModel | None, bytes | None]:
    """The model a replay uses, and its file's bytes: ``name`` when given, else the one
    attached to the log; None for strategies without one."""
    if strategy not in USES_MODEL:
        return None, None
    if name is not None:
        try:
            data = resolve_model(name).read_bytes()
        except (SemanticError, OSError) as err:
            raise ReplayError(f"model {name!r}: {err}") from None
        origin = name
    else:
        attached = reader.attachment(MODEL_ATTACHMENT)
        if attached is None:
            raise ReplayError(f"{reader.path}: no {MODEL_ATTACHMENT} attachment, and strategy "
                              f"{strategy.value} needs one ({origin_hint})")
        data, origin = attached, f"{reader.path}#{MODEL_ATTACHMENT}"
    try:
        return load_model_bytes(data, origin), data
    except (EpisodeError, SemanticError) as err:
        raise ReplayError(str(err)) from None


def replay_model(reader: LogReader, config: EpisodeConfig,
                 changes: Changes | None) -> tuple[SemanticModel | None, bytes | None]:
    """The model the replay uses: ``--model`` when given, else the one attached to the log."""
    return _load_model(config.strategy, changes.model if changes else None, reader, "give --model")


def _rebuild_real(reader: LogReader, changes: Changes, nodes: Nodes) -> Rebuilt:
    config = real_config(reader, changes)
    if nodes is Nodes.POLICY and not config.odometry:
        raise ReplayError(f"{reader.path}: no {Topic.ODOM}; a policy-only replay steps on it")
    explicit_model = changes.model
    if explicit_model is None and reader.attachment(MODEL_ATTACHMENT) is None:
        explicit_model = config.model  # an imported run: the named model (default: "default")
    model, model_data = _load_model(config.strategy, explicit_model, reader, "give --model")
    detector: Any = None
    if nodes is Nodes.ALL:
        detector, config = realrun.build_detector(config, reader)
    brain = real_brain(config, model, detector)
    inputs = [t.value for t in (*REAL_INPUTS, Topic.ODOM) if t in present_topics(reader)]
    if nodes is Nodes.POLICY:
        inputs = _policy_inputs(reader)
    feeder: Feeder = PassThrough() if nodes is Nodes.POLICY else RealRunFeeder(config)
    externals = {"detector": detector if detector is not None and not _stateful(detector) else None,
                 "model": model}
    return Rebuilt(brain, config, feeder, tuple(inputs), externals, model_data)


class Feeder(Protocol):
    """Logged messages in, the brain's inputs out (stateful feeders are part of a snapshot)."""

    def feed(self, message: LogMessage) -> list[tuple[str, Any, int]]: ...

    def finish(self) -> list[tuple[str, Any, int]]: ...


class PassThrough:
    def feed(self, message: LogMessage) -> list[tuple[str, Any, int]]:
        return [(message.topic, message.message, message.log_time_ns)]

    def finish(self) -> list[tuple[str, Any, int]]:
        return []


@dataclass
class Rebuilt:
    """A brain rebuilt from a log, and how to feed it."""

    brain: Brain
    config: EpisodeConfig | RealRunConfig
    feeder: Feeder
    topics: tuple[str, ...]  # the logged topics fed to it
    # Objects rebuilt with the brain that a snapshot refers to instead of storing.
    externals: dict[str, Any]
    model_data: bytes | None  # the semantic model's file, when the strategy uses one
    # A sim log's slam.… and mapping.… settings (a real run's are in its config).
    node_settings: tuple[tuple[str, str], ...] = ()

    @property
    def real_run(self) -> bool:
        return isinstance(self.config, RealRunConfig)

    def key(self, nodes: Nodes) -> dict[str, Any]:
        """What the brain was built from, for a snapshot's key."""
        config = self.config.to_json()
        model = hashlib.sha256(self.model_data).hexdigest() if self.model_data else ""
        key: dict[str, Any] = {"config": config, "model": model, "nodes": nodes.value}
        if self.node_settings:
            key["node_settings"] = [list(pair) for pair in self.node_settings]
        return key


def present_topics(reader: LogReader) -> set[str]:
    return {t.topic for t in reader.topics()}


def _policy_inputs(reader: LogReader) -> list[str]:
    present = present_topics(reader)
    logged = [t for t in LOGGED_BY_POLICY_REPLAY if t in present and t not in POLICY_INPUTS]
    return [t.value for t in (*POLICY_INPUTS, *logged)]


def _stateful(detector: Any) -> bool:
    """Whether a detector changes as it runs (the oracle draws noise) and so belongs in a
    snapshot; learned detectors and logged detections are functions of the frame."""
    return isinstance(detector, OracleDetector)


def is_real_run(reader: LogReader) -> bool:
    """A log without a sim configuration: an imported run, or a replay of one."""
    return reader.attachment("config.json") is None


def rebuild(reader: LogReader, changes: Changes | None = None, nodes: Nodes = Nodes.ALL) -> Rebuilt:
    """The brain of the log at ``reader`` (sim or real run) with ``changes`` applied."""
    changes = changes or Changes()
    present = present_topics(reader)
    if is_real_run(reader):
        needed: tuple[Topic, ...] = (POLICY_INPUTS if nodes is Nodes.POLICY else REAL_INPUTS)
    else:
        needed = POLICY_INPUTS if nodes is Nodes.POLICY else REQUIRED_INPUTS
    missing = [t.value for t in needed if t not in present]
    if missing:
        raise ReplayError(f"{reader.path}: no {', '.join(missing)} (inputs the brain needs)")
    if is_real_run(reader):
        return _rebuild_real(reader, changes, nodes)
    config = sim_config(reader, changes)
    model, model_data = replay_model(reader, config, changes)
    try:
        if nodes is Nodes.POLICY:
            brain = episode_brain(config, None, model)
            topics = _policy_inputs(reader)
        else:
            scene = _sim_scene(reader)
            brain = episode_brain(config, scene.instance_classes(), model, scene)
            topics = [t for t in topics_with_role(Role.INPUT) if t in present]
    except EpisodeError as err:
        raise ReplayError(f"{reader.path}: {err}") from None
    brain = with_node_settings(brain, changes, reader.path)
    externals = {"model": model,
                 "detector": None if _stateful(brain.detector) else brain.detector}
    node_settings = tuple((k, v) for k, v in changes.settings if node_setting(k))
    return Rebuilt(brain, config, PassThrough(), tuple(topics), externals, model_data,
                   node_settings)
