"""Replay: rebuild the brain from a log alone, feed it the logged inputs on the log's clock, and
collect what it outputs — then compare with what was logged, byte for byte.

A sim log's brain comes from its ``config.json`` and ``scene.toml``; a log without them is an
imported real run, whose brain ``replay.realrun`` builds (and a replay of it records as
``realrun.json``). A replay from a start time feeds the inputs before it without serialising what
they produce, from the log's start or from the newest snapshot before it (``replay.snapshot``),
and collects and verifies only what comes from the start time on.

Replay is open loop: the logged images do not follow a changed brain's choices.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, Protocol

from objnav.brain import Brain
from objnav.errors import ObjnavError
from objnav.hashing import file_sha256
from objnav.messages import Role, Topic, topics_with_role
from objnav.messages.typestore import typestore
from objnav.perception.oracle import OracleDetector
from objnav.policy import USES_MODEL, Strategy
from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel
from objnav.semantic.paper import resolve_model
from recorders.sim.episode import EpisodeConfig, episode_brain, load_model_bytes
from recorders.sim.errors import SceneError, SimError
from recorders.sim.scene import Scene, parse_scene
from replay import realrun
from replay.errors import ReplayError
from replay.jsonify import to_jsonable
from replay.reader import LogMessage, LogReader
from replay.realrun import (
    NODE_SETTINGS,
    REAL_COPIED,
    REAL_INPUTS,
    REALRUN_ATTACHMENT,
    DetectionSource,
    MountSource,
    RealRunConfig,
    RealRunFeeder,
    choose_mount,
    node_configs,
    real_brain,
    still_odometry,
)
from replay.rounding import rounding_difference
from replay.snapshot import (
    SnapshotHeader,
    brain_key,
    latest_before,
    read_snapshot,
    write_snapshot,
)

log = logging.getLogger("replay")

NS_PER_S = 1_000_000_000
MODEL_ATTACHMENT = "semantic_model.json"
REQUIRED_INPUTS = (Topic.CAMERA_INFO, Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE, Topic.ODOM)
POLICY_INPUTS = (Topic.CAMERA_INFO, Topic.DEPTH_IMAGE, Topic.DETECTIONS, Topic.ODOM)
# Outputs of the perception, localisation and mapping nodes that a policy-only replay reads from
# the log instead of recomputing them (the last two where the run had them).
LOGGED_BY_POLICY_REPLAY = (Topic.DETECTIONS, Topic.SLAM_POSE, Topic.SLAM_STATUS, Topic.MAP)
# Within one log time: what came before the policy's step, the odometry, what came after it.
_POLICY_TICK_ORDER: dict[str, int] = {Topic.ODOM: 1, Topic.SLAM_POSE: 2, Topic.SLAM_STATUS: 2,
                                      Topic.MAP: 2}
# Outputs added to the contract later, with the output each comes with: a log that has the
# companion but not the added topic was recorded before it existed, and verifies without it.
ADDED_OUTPUTS: dict[str, str] = {Topic.SLAM_STATUS: Topic.SLAM_POSE}


class Nodes(Enum):
    """Which nodes a replay re-runs: all of them on the logged sensors, or only the policy on
    the logged perception (detections)."""

    ALL = "all"
    POLICY = "policy"


OUTPUT_TOPICS = topics_with_role(Role.OUTPUT)
REPLAY_METADATA = "objnav.replay"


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


def _coerce(current: Any, text: str, key: str) -> Any:
    if isinstance(current, bool):
        if text.lower() in ("true", "1", "yes"):
            return True
        if text.lower() in ("false", "0", "no"):
            return False
        raise ReplayError(f"--set {key}={text}: expected true or false")
    if isinstance(current, Enum):
        try:
            return type(current)(text)
        except ValueError:
            raise ReplayError(f"--set {key}={text}: not one of "
                              f"{', '.join(str(e.value) for e in type(current))}") from None
    for kind in (int, float):
        if isinstance(current, kind):
            try:
                return kind(text)
            except ValueError:
                raise ReplayError(f"--set {key}={text}: expected {kind.__name__}") from None
    if isinstance(current, str):
        return text
    raise ReplayError(f"--set {key}: cannot set a value of type {type(current).__name__}")


def apply_setting(config: Any, key: str, text: str, full_key: str | None = None,
                  known_extra: Sequence[str] = ()) -> Any:
    """``config`` with the dotted ``key`` set from ``text`` (typed like the current value);
    ``known_extra`` names settings handled elsewhere (listed when ``key`` is unknown)."""
    full_key = full_key or key
    head, _, rest = key.partition(".")
    names = {f.name for f in dataclasses.fields(config)}
    if head not in names:
        known = sorted(names) + [f"{extra}.…" for extra in known_extra]
        raise ReplayError(f"--set {full_key}: unknown setting {head!r} (known: "
                          f"{', '.join(known)})")
    current = getattr(config, head)
    if rest:
        if not dataclasses.is_dataclass(current):
            raise ReplayError(f"--set {full_key}: {head} has no fields")
        return dataclasses.replace(config, **{head: apply_setting(current, rest, text, full_key)})
    if dataclasses.is_dataclass(current):
        raise ReplayError(f"--set {full_key}: name one of its fields ({head}.…)")
    value = _coerce(current, text, full_key)
    try:
        return dataclasses.replace(config, **{head: value})
    except (ValueError, ObjnavError) as err:  # the configuration's own checks (a range, a size)
        raise ReplayError(f"--set {full_key}={text}: {err}") from None


def parse_settings(pairs: Sequence[str]) -> tuple[tuple[str, str], ...]:
    parsed = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ReplayError(f"--set {pair}: expected KEY=VALUE")
        parsed.append((key.strip(), value.strip()))
    return tuple(parsed)


def episode_config(reader: LogReader, changes: Changes | None = None) -> EpisodeConfig:
    text = reader.attachment("config.json")
    if text is None:
        raise ReplayError(f"{reader.path}: no config.json attachment, so the brain cannot be "
                          "rebuilt (was it recorded by objnav record sim?)")
    try:
        config = EpisodeConfig.from_json(text.decode("utf-8"))
    except SimError as err:
        raise ReplayError(f"{reader.path}: config.json: {err}") from None
    if changes is not None:
        if changes.real_run_only:
            raise ReplayError(f"{reader.path}: {', '.join(changes.real_run_only)} apply to "
                              "imported real runs; a sim log's brain has the oracle detector and "
                              "the simulated camera mount")
        if changes.strategy is not None:
            config = dataclasses.replace(config, strategy=changes.strategy)
        settings = [(k, v) for k, v in changes.settings if not _node_setting(k)]
        if changes.target is not None:
            settings.insert(0, ("target", changes.target))
        for key, value in settings:
            try:
                config = apply_setting(config, key, value, known_extra=NODE_SETTINGS)
            except SimError as err:
                raise ReplayError(f"--set {key}={value}: {err}") from None
    return config


def _node_setting(key: str) -> bool:
    """A setting of the SLAM or mapping node (slam.KEY, mapping.KEY), which configure the
    brain rather than the episode."""
    return key.partition(".")[0] in NODE_SETTINGS


def with_node_settings(brain: Brain, changes: Changes | None, origin: Path) -> Brain:
    """A sim log's brain with the SLAM and mapping settings of ``changes`` applied."""
    settings = [(k, v) for k, v in (changes.settings if changes else ()) if _node_setting(k)]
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
    config = episode_config(reader, changes)
    model = replay_model(reader, config, changes)[0]
    if nodes is Nodes.POLICY:
        return with_node_settings(episode_brain(config, None, model), changes, reader.path), config
    scene = _sim_scene(reader)
    try:
        brain = episode_brain(config, scene.instance_classes(), model, scene)
        return with_node_settings(brain, changes, reader.path), config
    except SimError as err:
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
    except (SimError, SemanticError) as err:
        raise ReplayError(str(err)) from None


def replay_model(reader: LogReader, config: EpisodeConfig,
                 changes: Changes | None) -> tuple[SemanticModel | None, bytes | None]:
    """The model the replay uses: ``--model`` when given, else the one attached to the log."""
    return _load_model(config.strategy, changes.model if changes else None, reader, "give --model")


# --- real runs ----------------------------------------------------------------------------------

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
        if _node_setting(key):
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


# --- rebuilding, whichever the log -----------------------------------------------------------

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
    config = episode_config(reader, changes)
    model, model_data = replay_model(reader, config, changes)
    try:
        if nodes is Nodes.POLICY:
            brain = episode_brain(config, None, model)
            topics = _policy_inputs(reader)
        else:
            scene = _sim_scene(reader)
            brain = episode_brain(config, scene.instance_classes(), model, scene)
            topics = [t for t in topics_with_role(Role.INPUT) if t in present]
    except SimError as err:
        raise ReplayError(f"{reader.path}: {err}") from None
    brain = with_node_settings(brain, changes, reader.path)
    externals = {"model": model,
                 "detector": None if _stateful(brain.detector) else brain.detector}
    node_settings = tuple((k, v) for k, v in changes.settings if _node_setting(k))
    return Rebuilt(brain, config, PassThrough(), tuple(topics), externals, model_data,
                   node_settings)


# --- running ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Output:
    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass
class ReplayResult:
    source: Path
    config: EpisodeConfig | RealRunConfig
    changes: Changes
    inputs: int = 0  # inputs fed from the start time on
    outputs: list[Output] = field(default_factory=list)
    start_ns: int | None = None  # outputs from this log time on (None: from the start)
    fast_forwarded: int = 0  # inputs fed before the start time, their outputs dropped
    resumed_from: Path | None = None  # the snapshot the state before the start came from
    snapshots_written: list[Path] = field(default_factory=list)
    model_data: bytes | None = field(default=None, repr=False)
    # The brain as the replay left it (its map, its trajectory), for what is derived from them.
    brain: Brain | None = field(default=None, repr=False, compare=False)

    @property
    def real_run(self) -> bool:
        return isinstance(self.config, RealRunConfig)


@dataclass(frozen=True)
class Snapshots:
    """Where a replay keeps snapshots of its state: ``every_s`` > 0 writes one each that many
    seconds of log time; a replay from a start time resumes from the newest at or before it."""

    folder: Path
    every_s: float = 0.0


def _tick(message: LogMessage) -> int:
    """Messages of one log time in the order the live brain saw them (policy-only replay): the
    detections of a frame were made before the policy stepped on that tick's odometry, though
    logged after it; the tick's SLAM pose and map came after the step."""
    return _POLICY_TICK_ORDER.get(message.topic, 0)


def _by_log_time(messages: Iterable[LogMessage]) -> Iterator[list[LogMessage]]:
    batch: list[LogMessage] = []
    for message in messages:
        if batch and message.log_time_ns != batch[0].log_time_ns:
            yield batch
            batch = []
        batch.append(message)
    if batch:
        yield batch


def replay_log(reader: LogReader, changes: Changes | None = None,
               progress: Callable[[int], None] | None = None,
               nodes: Nodes = Nodes.ALL, *, start_ns: int | None = None,
               snapshots: Snapshots | None = None) -> ReplayResult:
    """Replay the log; with ``start_ns``, only outputs from that log time on are collected
    (the state before it is rebuilt by feeding the inputs before it, from the start or from a
    snapshot, without serialising what they produce)."""
    changes = changes or Changes()
    rebuilt = rebuild(reader, changes, nodes)
    brain, feeder = rebuilt.brain, rebuilt.feeder
    result = ReplayResult(reader.path, rebuilt.config, changes, start_ns=start_ns,
                          model_data=rebuilt.model_data)
    source_sha = key = ""
    resume_ns: int | None = None
    fed = 0
    if snapshots is not None:
        source_sha = file_sha256(reader.path)
        key = brain_key(rebuilt.key(nodes))
        found = (latest_before(snapshots.folder, source_sha, key, start_ns)
                 if start_ns is not None else None)
        if found is not None:
            path, _ = found
            header, (brain, feeder) = read_snapshot(path, rebuilt.externals)
            resume_ns, fed = header.time_ns, header.inputs
            result.resumed_from = path
    every_ns = round(snapshots.every_s * NS_PER_S) if snapshots and snapshots.every_s > 0 else 0
    origin = reader.index.start_ns
    next_snapshot = (origin + every_ns * ((max(resume_ns or origin, origin) - origin) // every_ns + 1)
                     if every_ns else None)
    store = typestore()

    def step(inputs: list[tuple[str, Any, int]]) -> None:
        for topic, message, log_time in inputs:
            for out_topic, out, out_time in brain.on_message(topic, message, log_time):
                if start_ns is None or out_time >= start_ns:
                    msgtype = out.__msgtype__
                    result.outputs.append(Output(out_topic, msgtype, out_time,
                                                 bytes(store.serialize_cdr(out, msgtype))))

    for batch in _by_log_time(reader.messages(list(rebuilt.topics), start_ns=resume_ns)):
        log_time = batch[0].log_time_ns
        if next_snapshot is not None and log_time >= next_snapshot and snapshots is not None:
            header = SnapshotHeader(source_sha, key, log_time, fed)
            result.snapshots_written.append(
                write_snapshot(snapshots.folder, header, (brain, feeder), rebuilt.externals))
            next_snapshot = origin + every_ns * ((log_time - origin) // every_ns + 1)
        if nodes is Nodes.POLICY:
            batch.sort(key=_tick)
        for message in batch:
            fed += 1
            if start_ns is None or log_time >= start_ns:
                result.inputs += 1
            else:
                result.fast_forwarded += 1
            step(feeder.feed(message))
            if progress is not None and fed % 200 == 0:
                progress(200)
    step(feeder.finish())
    result.brain = brain
    return result


# --- verification -------------------------------------------------------------------------------

@dataclass
class TopicComparison:
    topic: str
    matched: int = 0
    mismatched: int = 0
    missing: int = 0  # logged, not replayed
    extra: int = 0  # replayed, not logged
    # Messages whose bytes differ in floating-point rounding only (replay.rounding), and by how
    # much at most.
    rounded: int = 0
    largest_rounding: float = 0.0

    @property
    def identical(self) -> bool:
        """Every message byte for byte."""
        return self.equivalent and not self.rounded

    @property
    def equivalent(self) -> bool:
        """Every message byte for byte, or differing in floating-point rounding only."""
        return not (self.mismatched or self.missing or self.extra)


@dataclass(frozen=True)
class Divergence:
    log_time_ns: int
    topic: str
    index: int
    kind: str  # mismatch, missing, extra
    fields: tuple[str, ...] = ()


@dataclass
class VerifyReport:
    source: Path
    topics: list[TopicComparison]
    first: Divergence | None
    # Replayed outputs the log was recorded before (ADDED_OUTPUTS), so not compared.
    not_compared: tuple[str, ...] = ()

    @property
    def identical(self) -> bool:
        return all(t.identical for t in self.topics)

    @property
    def equivalent(self) -> bool:
        """Identical, or differing in floating-point rounding only (as a CPU with other vector
        kernels than the recording's computes)."""
        return all(t.equivalent for t in self.topics)

    @property
    def rounded(self) -> list[TopicComparison]:
        """The topics with messages that differ in rounding only."""
        return [t for t in self.topics if t.rounded]

    def to_json(self) -> dict[str, Any]:
        return {
            "log": str(self.source), "identical": self.identical, "equivalent": self.equivalent,
            "topics": {t.topic: {"matched": t.matched, "mismatched": t.mismatched,
                                 "missing": t.missing, "extra": t.extra, "rounded": t.rounded,
                                 "largest_rounding": t.largest_rounding}
                       for t in self.topics},
            "first_divergence": None if self.first is None else {
                "log_time_ns": self.first.log_time_ns, "topic": self.first.topic,
                "index": self.first.index, "kind": self.first.kind,
                "fields": list(self.first.fields)},
            "not_compared": list(self.not_compared),
        }


def field_differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Dotted paths where two JSON-like values differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        found = []
        for key in sorted(set(a) | set(b)):
            found += field_differences(a.get(key), b.get(key), f"{path}.{key}" if path else key)
        return found
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        found = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found += field_differences(x, y, f"{path}[{i}]")
        return found
    return [] if a == b else [path or "(message)"]


def check_verifiable(reader: LogReader) -> None:
    """Refuse to verify an imported run: its outputs were made by the robot, not by a brain
    objnav can rebuild, so there is nothing they should equal."""
    if is_real_run(reader) and reader.attachment(REALRUN_ATTACHMENT) is None:
        raise ReplayError(f"{reader.path}: an imported run; its logged outputs come from the "
                          "robot, not from a brain replay can rebuild, so there is nothing to "
                          "verify against (replay it with -o OUT, then verify OUT)")


def recorded_start(reader: LogReader) -> int | None:
    """The start time of the partial replay that wrote this log, if one did."""
    text = reader.metadata().get(REPLAY_METADATA, {}).get("start_ns", "")
    return int(text) if text.isdigit() else None


def _comparable_until(reader: LogReader) -> int | None:
    """For a truncated log, the time of its last input: what that input made may have been in
    the lost part, so outputs are compared only before it (None: compare everything)."""
    if reader.index.truncated_at is None:
        return None
    last = max((m.log_time_ns for m in reader.raw_messages(topics_with_role(Role.INPUT))),
               default=None)
    if last is not None:
        log.warning("%s: truncated: outputs compared up to its last complete input, at log time "
                    "%d", reader.path, last)
    return last


def verify(reader: LogReader, result: ReplayResult, nodes: Nodes = Nodes.ALL) -> VerifyReport:
    """Every replayed output against the logged one; from ``result.start_ns`` on when the replay
    started later."""
    check_verifiable(reader)
    until = _comparable_until(reader)
    present = {t.topic for t in reader.topics()}
    produced = set(OUTPUT_TOPICS) - (set(LOGGED_BY_POLICY_REPLAY) if nodes is Nodes.POLICY else set())
    if result.real_run:  # a robot's own /tf is copied into its replays; its brain makes none
        produced -= set(REAL_COPIED)
    newer = {t for t, companion in ADDED_OUTPUTS.items() if t not in present and companion in present}
    topics = sorted(((produced & present) | {o.topic for o in result.outputs}) - newer)
    logged: dict[str, list[tuple[int, bytes, str]]] = {t: [] for t in topics}
    for message in reader.raw_messages(topics, start_ns=result.start_ns, end_ns=until):
        logged[message.topic].append((message.log_time_ns, message.data, message.msgtype))
    replayed: dict[str, list[Output]] = {t: [] for t in topics}
    for output in result.outputs:
        if output.topic in replayed and (until is None or output.log_time_ns < until):
            replayed[output.topic].append(output)
    comparisons = []
    divergences: list[Divergence] = []
    store = typestore()
    for topic in topics:
        comparison = TopicComparison(topic)
        old, new = logged[topic], replayed[topic]
        for i in range(max(len(old), len(new))):
            if i >= len(new):
                comparison.missing += 1
                divergences.append(Divergence(old[i][0], topic, i, "missing"))
            elif i >= len(old):
                comparison.extra += 1
                divergences.append(Divergence(new[i].log_time_ns, topic, i, "extra"))
            elif old[i][0] == new[i].log_time_ns and old[i][1] == new[i].data:
                comparison.matched += 1
            else:
                fields: tuple[str, ...] = ()
                try:
                    a = to_jsonable(store.deserialize_cdr(old[i][1], old[i][2]), None)
                    b = to_jsonable(store.deserialize_cdr(new[i].data, new[i].msgtype), None)
                except Exception:  # a damaged logged message: the bytes differ, that is all
                    a = b = None
                    fields = ("(undecodable logged message)",)
                rounding = (rounding_difference(a, b)
                            if a is not None and old[i][0] == new[i].log_time_ns else None)
                if rounding is not None:
                    comparison.rounded += 1
                    comparison.largest_rounding = max(comparison.largest_rounding, rounding)
                    continue
                comparison.mismatched += 1
                if a is not None:
                    fields = tuple(field_differences(a, b)[:8])
                if old[i][0] != new[i].log_time_ns:
                    fields = ("log_time", *fields)
                divergences.append(Divergence(min(old[i][0], new[i].log_time_ns), topic, i,
                                              "mismatch", fields))
        comparisons.append(comparison)
    first = min(divergences, key=lambda d: (d.log_time_ns, d.topic, d.index), default=None)
    not_compared = tuple(sorted(t for t in newer if any(o.topic == t for o in result.outputs)))
    return VerifyReport(reader.path, comparisons, first, not_compared)


# --- writing ------------------------------------------------------------------------------------

def copied_topics(result: ReplayResult, nodes: Nodes) -> list[str]:
    """The logged topics a replayed log carries besides the outputs: the inputs (all of them,
    so that a partial replay's log replays from its start time again), ground truth, and what a
    policy-only replay ran on; a real run's TF tree as well."""
    copied = list(topics_with_role(Role.INPUT) + topics_with_role(Role.EVALUATION))
    if result.real_run:
        copied.extend(t for t in REAL_COPIED if t not in copied)
    if nodes is Nodes.POLICY:
        copied.extend(t.value for t in LOGGED_BY_POLICY_REPLAY if t.value not in copied)
    return copied


def write_replayed(path: Path, reader: LogReader, result: ReplayResult, *,
                   overwrite: bool = False, inputs: Iterable[str] = (),
                   source_name: str | None = None) -> None:
    """A log of the replay's outputs (plus the given logged topics), with the source's
    attachments and metadata, the configuration and model the brain was built from, and an
    ``objnav.replay`` record of what was changed (naming the source as ``source_name``, e.g.
    the URL it was fetched from, or else by its path)."""
    from recorders.mcap import Attachment, LogWriter
    from recorders.mcap.writer import LogExistsError

    config_name = REALRUN_ATTACHMENT if result.real_run else "config.json"
    replaced = {config_name: result.config.to_json().encode()}
    if result.model_data is not None:
        replaced[MODEL_ATTACHMENT] = result.model_data
    record = {"source": source_name or str(reader.path), "source_sha256": file_sha256(reader.path),
              "changes": json.dumps(result.changes.describe(), sort_keys=True),
              "mode": "open loop"}
    if result.start_ns is not None:
        record["start_ns"] = str(result.start_ns)
    if result.real_run:
        record["brain"] = "real run"
    try:
        writer = LogWriter(path, overwrite=overwrite)
    except LogExistsError as err:
        raise ReplayError(str(err)) from None
    with writer:
        for attachment in reader.attachments():
            data = replaced.pop(attachment.name, bytes(attachment.data))
            writer.attach(Attachment(attachment.name, attachment.media_type, data,
                                     attachment.log_time, attachment.create_time))
        for name, data in replaced.items():
            writer.attach(Attachment(name, "application/json", data))
        for name, metadata in reader.metadata().items():
            writer.add_metadata(name, metadata)
        writer.add_metadata(REPLAY_METADATA, record)
        present = present_topics(reader)
        wanted = [t for t in inputs if t in present]
        logged = list(reader.raw_messages(wanted)) if wanted else []
        merged = sorted([(m.log_time_ns, 0, i, m.topic, m.msgtype, m.data)
                         for i, m in enumerate(logged)]
                        + [(o.log_time_ns, 1, i, o.topic, o.msgtype, o.data)
                           for i, o in enumerate(result.outputs)])
        for log_time, _, _, topic, msgtype, data in merged:
            writer.write_serialized(topic, msgtype, data, log_time)


__all__ = ["Changes", "Nodes", "Rebuilt", "ReplayResult", "Snapshots", "VerifyReport",
           "copied_topics", "rebuild", "recorded_start", "replay_log", "verify", "write_replayed"]
