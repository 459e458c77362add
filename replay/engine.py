"""Replay: rebuild the brain from a log alone, feed it the logged inputs on the log's clock, and
collect what it outputs — then compare with what was logged, byte for byte.

Replay is open loop: the logged images do not follow a changed brain's choices.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from objnav.brain import Brain
from objnav.messages import Role, Topic, topics_with_role
from objnav.messages.typestore import typestore
from objnav.policy import USES_MODEL, Strategy
from objnav.semantic.errors import SemanticError
from objnav.semantic.model import SemanticModel
from objnav.semantic.paper import load_model
from recorders.sim.episode import EpisodeConfig, episode_brain, load_model_bytes
from recorders.sim.errors import SceneError, SimError
from recorders.sim.scene import parse_scene
from replay.errors import ReplayError
from replay.jsonify import to_jsonable
from replay.reader import LogReader

REQUIRED_INPUTS = (Topic.CAMERA_INFO, Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE, Topic.ODOM)
POLICY_INPUTS = (Topic.CAMERA_INFO, Topic.DEPTH_IMAGE, Topic.DETECTIONS, Topic.ODOM)
# Outputs of the perception, localisation and mapping nodes that a policy-only replay reads from
# the log instead of recomputing them (the last two where the run had them).
LOGGED_BY_POLICY_REPLAY = (Topic.DETECTIONS, Topic.SLAM_POSE, Topic.MAP)
# Within one log time: what came before the policy's step, the odometry, what came after it.
_POLICY_TICK_ORDER = {Topic.ODOM: 1, Topic.SLAM_POSE: 2, Topic.MAP: 2}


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
    (``oracle.min_pixels=50``, ``robot.max_linear_mps=0.2``, ``target=keyboard``)."""

    strategy: Strategy | None = None
    settings: tuple[tuple[str, str], ...] = ()
    model: str | None = None  # a model name or file instead of the logged one

    @property
    def empty(self) -> bool:
        return self.strategy is None and not self.settings and self.model is None

    def describe(self) -> dict[str, str]:
        described = {key: value for key, value in self.settings}
        if self.strategy is not None:
            described["strategy"] = self.strategy.value
        if self.model is not None:
            described["model"] = self.model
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


def apply_setting(config: Any, key: str, text: str, full_key: str | None = None) -> Any:
    """``config`` with the dotted ``key`` set from ``text`` (typed like the current value)."""
    full_key = full_key or key
    head, _, rest = key.partition(".")
    names = {f.name for f in dataclasses.fields(config)}
    if head not in names:
        raise ReplayError(f"--set {full_key}: unknown setting {head!r} (known: "
                          f"{', '.join(sorted(names))})")
    current = getattr(config, head)
    if rest:
        if not dataclasses.is_dataclass(current):
            raise ReplayError(f"--set {full_key}: {head} has no fields")
        return dataclasses.replace(config, **{head: apply_setting(current, rest, text, full_key)})
    if dataclasses.is_dataclass(current):
        raise ReplayError(f"--set {full_key}: name one of its fields ({head}.…)")
    return dataclasses.replace(config, **{head: _coerce(current, text, full_key)})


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
        if changes.strategy is not None:
            config = dataclasses.replace(config, strategy=changes.strategy)
        for key, value in changes.settings:
            try:
                config = apply_setting(config, key, value)
            except SimError as err:
                raise ReplayError(f"--set {key}={value}: {err}") from None
    return config


def rebuild_brain(reader: LogReader, changes: Changes | None = None,
                  nodes: Nodes = Nodes.ALL) -> tuple[Brain, EpisodeConfig]:
    config = episode_config(reader, changes)
    if nodes is Nodes.POLICY:
        return episode_brain(config, None, replay_model(reader, config, changes)), config
    scene_text = reader.attachment("scene.toml")
    if scene_text is None:
        raise ReplayError(f"{reader.path}: no scene.toml attachment (the oracle detector needs "
                          "the scene's instance table)")
    try:
        scene = parse_scene(scene_text.decode("utf-8"), Path(f"{reader.path}#scene.toml"))
    except SceneError as err:
        raise ReplayError(str(err)) from None
    return (episode_brain(config, scene.instance_classes(), replay_model(reader, config, changes)),
            config)


def replay_model(reader: LogReader, config: EpisodeConfig,
                 changes: Changes | None) -> SemanticModel | None:
    """The model the replay uses: ``--model`` when given, else the one attached to the log."""
    if config.strategy not in USES_MODEL:
        return None
    if changes is not None and changes.model is not None:
        try:
            return load_model(changes.model)
        except SemanticError as err:
            raise ReplayError(str(err)) from None
    data = reader.attachment("semantic_model.json")
    if data is None:
        raise ReplayError(f"{reader.path}: no semantic_model.json attachment, and strategy "
                          f"{config.strategy.value} needs one (give --model)")
    try:
        return load_model_bytes(data, f"{reader.path}#semantic_model.json")
    except (SimError, SemanticError) as err:
        raise ReplayError(str(err)) from None


@dataclass(frozen=True)
class Output:
    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass
class ReplayResult:
    source: Path
    config: EpisodeConfig
    changes: Changes
    inputs: int = 0
    outputs: list[Output] = field(default_factory=list)
    # The brain as the replay left it (its map, its trajectory), for what is derived from them.
    brain: Brain | None = field(default=None, repr=False, compare=False)


def _policy_order(messages: Iterable[Any]) -> Iterable[Any]:
    """Messages of one log time in the order the live brain saw them: the detections of a frame
    were made before the policy stepped on that tick's odometry, though logged after it; the
    tick's SLAM pose and map came after the step."""
    def tick(message: Any) -> int:
        return _POLICY_TICK_ORDER.get(message.topic, 0)

    batch: list[Any] = []
    for message in messages:
        if batch and message.log_time_ns != batch[0].log_time_ns:
            yield from sorted(batch, key=tick)
            batch = []
        batch.append(message)
    yield from sorted(batch, key=tick)


def replay_log(reader: LogReader, changes: Changes | None = None,
               progress: Callable[[int], None] | None = None,
               nodes: Nodes = Nodes.ALL) -> ReplayResult:
    changes = changes or Changes()
    present = {t.topic for t in reader.topics()}
    needed = POLICY_INPUTS if nodes is Nodes.POLICY else REQUIRED_INPUTS
    missing = [t.value for t in needed if t not in present]
    if missing:
        raise ReplayError(f"{reader.path}: no {', '.join(missing)} (inputs the brain needs)")
    brain, config = rebuild_brain(reader, changes, nodes)
    result = ReplayResult(reader.path, config, changes, brain=brain)
    store = typestore()
    if nodes is Nodes.POLICY:
        logged = [t for t in LOGGED_BY_POLICY_REPLAY if t in present and t not in POLICY_INPUTS]
        stream: Iterable[Any] = _policy_order(reader.messages([*POLICY_INPUTS, *logged]))
    else:
        stream = reader.messages([t for t in topics_with_role(Role.INPUT) if t in present])
    for message in stream:
        result.inputs += 1
        for topic, out, log_time in brain.on_message(message.topic, message.message,
                                                     message.log_time_ns):
            msgtype = out.__msgtype__
            result.outputs.append(Output(topic, msgtype, log_time,
                                         bytes(store.serialize_cdr(out, msgtype))))
        if progress is not None and result.inputs % 200 == 0:
            progress(200)
    return result


# --- verification -------------------------------------------------------------------------------

@dataclass
class TopicComparison:
    topic: str
    matched: int = 0
    mismatched: int = 0
    missing: int = 0  # logged, not replayed
    extra: int = 0  # replayed, not logged

    @property
    def identical(self) -> bool:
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

    @property
    def identical(self) -> bool:
        return all(t.identical for t in self.topics)

    def to_json(self) -> dict[str, Any]:
        return {
            "log": str(self.source), "identical": self.identical,
            "topics": {t.topic: {"matched": t.matched, "mismatched": t.mismatched,
                                 "missing": t.missing, "extra": t.extra} for t in self.topics},
            "first_divergence": None if self.first is None else {
                "log_time_ns": self.first.log_time_ns, "topic": self.first.topic,
                "index": self.first.index, "kind": self.first.kind,
                "fields": list(self.first.fields)},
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


def verify(reader: LogReader, result: ReplayResult, nodes: Nodes = Nodes.ALL) -> VerifyReport:
    present = {t.topic for t in reader.topics()}
    produced = set(OUTPUT_TOPICS) - (set(LOGGED_BY_POLICY_REPLAY) if nodes is Nodes.POLICY else set())
    topics = sorted((produced & present) | {o.topic for o in result.outputs})
    logged: dict[str, list[tuple[int, bytes, str]]] = {t: [] for t in topics}
    for message in reader.raw_messages(topics):
        logged[message.topic].append((message.log_time_ns, message.data, message.msgtype))
    replayed: dict[str, list[Output]] = {t: [] for t in topics}
    for output in result.outputs:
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
                comparison.mismatched += 1
                fields: tuple[str, ...] = ()
                if not divergences or divergences[0].log_time_ns >= min(old[i][0],
                                                                       new[i].log_time_ns):
                    try:
                        a = to_jsonable(store.deserialize_cdr(old[i][1], old[i][2]), None)
                        b = to_jsonable(store.deserialize_cdr(new[i].data, new[i].msgtype), None)
                        fields = tuple(field_differences(a, b)[:8])
                    except Exception:  # a damaged logged message: the bytes differ, that is all
                        fields = ("(undecodable logged message)",)
                    if old[i][0] != new[i].log_time_ns:
                        fields = ("log_time", *fields)
                divergences.append(Divergence(min(old[i][0], new[i].log_time_ns), topic, i,
                                              "mismatch", fields))
        comparisons.append(comparison)
    first = min(divergences, key=lambda d: (d.log_time_ns, d.topic, d.index), default=None)
    return VerifyReport(reader.path, comparisons, first)


# --- writing ------------------------------------------------------------------------------------

def write_replayed(path: Path, reader: LogReader, result: ReplayResult, *,
                   overwrite: bool = False, inputs: Iterable[str] = ()) -> None:
    """A log of the replay's outputs (plus the given logged topics), with the source's
    attachments and metadata and an ``objnav.replay`` record of what was changed."""
    import hashlib

    from recorders.mcap import Attachment, LogWriter
    from recorders.mcap.writer import LogExistsError

    digest = hashlib.sha256()
    with open(reader.path, "rb") as source:
        for block in iter(lambda: source.read(1 << 20), b""):
            digest.update(block)
    try:
        writer = LogWriter(path, overwrite=overwrite)
    except LogExistsError as err:
        raise ReplayError(str(err)) from None
    with writer:
        for attachment in reader.attachments():
            data = bytes(attachment.data)
            if attachment.name == "config.json":
                data = result.config.to_json().encode()
            writer.attach(Attachment(attachment.name, attachment.media_type, data,
                                     attachment.log_time, attachment.create_time))
        for name, record in reader.metadata().items():
            writer.add_metadata(name, record)
        writer.add_metadata(REPLAY_METADATA, {
            "source": str(reader.path), "source_sha256": digest.hexdigest(),
            "changes": json.dumps(result.changes.describe(), sort_keys=True),
            "mode": "open loop"})
        logged = [m for m in reader.raw_messages(list(inputs))] if inputs else []
        merged = sorted([(m.log_time_ns, 0, i, m.topic, m.msgtype, m.data)
                         for i, m in enumerate(logged)]
                        + [(o.log_time_ns, 1, i, o.topic, o.msgtype, o.data)
                           for i, o in enumerate(result.outputs)])
        for log_time, _, _, topic, msgtype, data in merged:
            writer.write_serialized(topic, msgtype, data, log_time)


__all__ = ["Changes", "ReplayResult", "VerifyReport", "replay_log", "verify",
           "write_replayed"]
