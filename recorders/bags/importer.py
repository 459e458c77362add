"""``objnav import``: ROS 1 and ROS 2 bags into one objnav log.

The import first plans every topic of every bag — mapped onto a contract topic (with the
conversion its type needs), kept under its own name, read into the TF tree, or skipped with the
reason — then reads the planned connections of all bags in receive-time order and writes them
with the bags' receive times as log times (header stamps stay in the messages). Nothing is
dropped silently: what was skipped, and every message that did not convert, is in the summary
table and in the log's ``import_summary.json`` attachment. A mapped topic of which no message
converted, or depth that converted to nothing but zeros, fails the import (the summary still
shown) unless partial logs are allowed. The log appears only when complete.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from objnav.messages.convert import StampedPose, time_from_msg
from objnav.messages.topics import spec_for
from objnav.tf import Transform
from recorders.bags import convert as cv
from recorders.bags.errors import (
    BagError,
    ConversionError,
    IncompleteImportError,
    NothingToImportError,
)
from recorders.bags.names import frame_key
from recorders.bags.output import atomic_log, check_output
from recorders.bags.profiles import IMPORT_TARGETS, Profile, TfPose, dump_profile
from recorders.bags.routes import (
    KEPT_AS,
    TF_TYPES,
    Converter,
    ConvertOptions,
    DepthConverter,
    Kind,
    route_for,
    target_type,
)
from recorders.bags.sources import OpenBag, SourceConnection, merged_messages, open_bags
from recorders.bags.summary import SUMMARY_ATTACHMENT, Action, ImportSummary, SkipReason, TopicRow
from recorders.bags.tf import PoseTrack, TfBuffer
from recorders.bags.types import Decoder, DefinitionProblem, Retyper, TypeRegistry
from recorders.logwriter import Attachment, RunMetadata, WriterOptions
from recorders.logwriter.writer import LogWriter

log = logging.getLogger("recorders.bags")

GENERIC_PROFILE = "generic"
PROFILE_ATTACHMENT = "import_profile.toml"
SOURCE = "import"

_DEFINITION_REASONS = {
    TypeRegistry.NO_DEFINITION: SkipReason.NO_DEFINITION,
    TypeRegistry.BAD_DEFINITION: SkipReason.BAD_DEFINITION,
    TypeRegistry.INCOMPATIBLE: SkipReason.INCOMPATIBLE,
}


@dataclass(frozen=True)
class ImportOptions:
    profile: Profile | None = None  # None: the generic mapping
    overwrite: bool = False
    keep_unmapped: bool = False  # keep every topic the profile does not name
    target: str = ""  # the navigation target, recorded in the run metadata
    progress: bool = False
    writer: WriterOptions | None = None
    # Write the log even when a mapped topic converted nothing (or depth held no reading).
    allow_partial: bool = False
    depth_per_metre: Fraction | None = None  # --depth-scale: depth units a metre, every encoding


# --- the plan ---------------------------------------------------------------------------------

@dataclass
class _Topic:
    """One row of the summary while the import runs: a source topic and what becomes of it."""

    source: str
    msgtype: str
    connections: list[SourceConnection]
    action: Action
    target: str = ""
    target_type: str = ""
    reason: SkipReason | None = None
    note: str = ""
    written: int = 0
    failed: int = 0
    converter: Converter | None = None  # mapped topics: the one converter of all connections

    @property
    def messages(self) -> int:
        return sum(c.count for c in self.connections)

    def skip(self, reason: SkipReason, note: str = "") -> None:
        self.action, self.reason, self.note = Action.SKIPPED, reason, note
        self.target = self.target_type = ""

    def fail(self, why: str) -> None:
        self.failed += 1
        if self.failed == 1:
            self.note = f"{self.note}; first failure: {why}" if self.note else f"first failure: {why}"

    def row(self) -> TopicRow:
        return TopicRow(self.source, self.msgtype, self.action, self.target, self.target_type,
                        self.messages, self.written, self.failed, self.reason, self.note)


# A handler writes what one decoded message becomes; it raises to have the message counted failed.
Handler = Callable[[LogWriter, int, bytes, Any], None]


@dataclass
class _Consumer:
    topic: _Topic
    handle: Handler
    needs_decoding: bool = True
    counts_writes: bool = True  # TF readers write composed poses, which count on their own rows


@dataclass
class _TfTrack:
    spec: TfPose
    track: PoseTrack
    row: _Topic


@dataclass
class _Plan:
    topics: list[_Topic] = field(default_factory=list)
    consumers: dict[int, list[_Consumer]] = field(default_factory=dict)  # by id(connection)
    decoders: dict[int, Decoder] = field(default_factory=dict)
    tf_tracks: list[_TfTrack] = field(default_factory=list)
    tf_buffer: TfBuffer = field(default_factory=TfBuffer)
    claimed: dict[str, str] = field(default_factory=dict)  # output topic -> source that feeds it

    def add_consumer(self, connection: SourceConnection, consumer: _Consumer) -> None:
        self.consumers.setdefault(id(connection), []).append(consumer)


def _group(bags: Sequence[OpenBag]) -> dict[tuple[str, str], list[SourceConnection]]:
    """Connections by (topic in objnav's spelling, type), in the order the bags list them."""
    groups: dict[tuple[str, str], list[SourceConnection]] = {}
    for bag in bags:
        for connection in bag.connections:
            groups.setdefault((connection.key, connection.msgtype), []).append(connection)
    return groups


class _Planner:
    def __init__(self, plan: _Plan, registry: TypeRegistry, convert: ConvertOptions) -> None:
        self.plan = plan
        self.registry = registry
        self.convert = convert

    def _decoders(self, topic: _Topic) -> list[tuple[SourceConnection, Decoder]]:
        """Decoders of the topic's connections; skips the topic when none has one."""
        if topic.messages == 0:
            topic.skip(SkipReason.EMPTY, "no messages in the bags")
            return []
        found: list[tuple[SourceConnection, Decoder]] = []
        problem: DefinitionProblem | None = None
        for connection in topic.connections:
            if connection.count == 0:
                continue
            try:
                decoder = self.plan.decoders.get(id(connection)) or self.registry.decoder(connection)
            except DefinitionProblem as err:
                problem = problem or err
                topic.failed += connection.count
                continue
            self.plan.decoders[id(connection)] = decoder
            found.append((connection, decoder))
        if not found and problem is not None:
            topic.failed = 0
            topic.skip(_DEFINITION_REASONS[problem.reason], problem.note)
        elif problem is not None:
            topic.note = f"some connections skipped: {problem.note}"
        return found

    def claim(self, topic: _Topic, name: str) -> bool:
        owner = self.plan.claimed.get(name)
        if owner is not None:
            reason = SkipReason.SHADOWED if spec_for(name) else SkipReason.NAME_TAKEN
            topic.skip(reason, f"{name} is fed by {owner}")
            return False
        return True

    def mapped(self, topic: _Topic, target: str) -> bool:
        """Plan ``topic`` onto the contract topic ``target``; False when it is skipped."""
        spec = spec_for(target)
        assert spec is not None
        if not self.claim(topic, target):
            return False
        try:
            route = route_for(spec.topic, topic.msgtype)
        except ConversionError as err:
            topic.skip(SkipReason.UNKNOWN_TYPE, str(err))
            return False
        decoders = self._decoders(topic)
        if not decoders:
            return False
        # One converter for all the topic's connections: some keep state (a Path's last pose).
        converter = route.make(self.convert) if route.make is not None else None
        topic.converter = converter
        consumers = []
        for connection, decoder in decoders:
            if route.kind is Kind.SAME:
                try:
                    consumer = self._same(topic, decoder, target)
                except DefinitionProblem as err:
                    topic.skip(_DEFINITION_REASONS[err.reason], err.note)
                    return False
            else:
                assert converter is not None
                consumer = _Consumer(topic, _converted(converter, target))
            consumers.append((connection, consumer))
        for connection, consumer in consumers:
            self.plan.add_consumer(connection, consumer)
        topic.action, topic.target, topic.target_type = Action.MAPPED, target, target_type(spec.topic)
        topic.note = route.note if not topic.note else f"{route.note}; {topic.note}"
        self.plan.claimed[target] = topic.source
        return True

    def kept(self, topic: _Topic,
             decoders: list[tuple[SourceConnection, Decoder]] | None = None) -> bool:
        """Plan ``topic`` under its own name; False when it is skipped."""
        name = topic.source
        spec = spec_for(name)
        out_type = KEPT_AS.get(topic.msgtype, topic.msgtype)
        if spec is not None and spec.msgtype != out_type:
            topic.skip(SkipReason.UNKNOWN_TYPE,
                       f"{name} carries {spec.msgtype} in the objnav contract")
            return False
        if not self.claim(topic, name):
            return False
        decoders = self._decoders(topic) if decoders is None else decoders
        if not decoders:
            return False
        consumers = []
        for connection, decoder in decoders:
            try:
                if out_type == topic.msgtype:
                    self.registry.keep_type(connection, decoder)
                consumer = self._same(topic, decoder, name, out_type)
            except DefinitionProblem as err:
                topic.skip(_DEFINITION_REASONS[err.reason], err.note)
                return False
            consumers.append((connection, consumer))
        for connection, consumer in consumers:
            self.plan.add_consumer(connection, consumer)
        topic.action, topic.target, topic.target_type = Action.KEPT, name, out_type
        if out_type != topic.msgtype:
            topic.note = "; ".join(n for n in (f"as {out_type}, its ROS 2 successor", topic.note) if n)
        self.plan.claimed[name] = topic.source
        return True

    def _same(self, topic: _Topic, decoder: Decoder, out: str,
              out_type: str | None = None) -> _Consumer:
        """Writes messages of the source type as the target type of the same name (or
        ``out_type``); a DefinitionProblem when the two do not fit."""
        out_type = out_type or decoder.msgtype
        if out_type == decoder.msgtype and self.registry.same_definition(decoder):
            return _Consumer(topic, _passthrough(out, out_type), needs_decoding=False)
        return _Consumer(topic, _retyped(self.registry.retyper(decoder, out_type), out))

    def tf(self, topic: _Topic, static: bool, keep: bool) -> bool:
        """Read ``topic`` into the TF tree (and keep it in the log as well when ``keep``)."""
        if topic.msgtype not in TF_TYPES:
            topic.skip(SkipReason.UNKNOWN_TYPE, f"a TF topic of {topic.msgtype}, not "
                                                f"{' or '.join(TF_TYPES)}")
            return False
        decoders = self._decoders(topic)
        if not decoders:
            return False
        what = "static transforms" if static else "transforms"
        if keep and self.kept(topic, decoders):
            topic.note = "; ".join(n for n in (topic.note, "also read into the TF tree") if n)
        else:
            # A topic that could not be kept still feeds the TF tree; the row says both.
            why = topic.reason.value if keep and topic.reason else ""
            topic.note = f"{what}; not kept: {why}, {topic.note}" if why else what
            topic.action, topic.reason = Action.TF, None
        for connection, _decoder in decoders:
            self.plan.add_consumer(connection, _Consumer(topic, _tf_reader(self.plan, static),
                                                         counts_writes=False))
        return True


# --- handlers ---------------------------------------------------------------------------------

def _passthrough(out: str, msgtype: str) -> Handler:
    def handle(writer: LogWriter, t: int, data: bytes, _message: Any) -> None:
        writer.write_serialized(out, msgtype, data, t)
    return handle


def _retyped(retyper: Retyper, out: str) -> Handler:
    def handle(writer: LogWriter, t: int, _data: bytes, message: Any) -> None:
        writer.write(out, retyper(message), t)
    return handle


def _converted(converter: Callable[[Any], list[Any]], out: str) -> Handler:
    def handle(writer: LogWriter, t: int, _data: bytes, message: Any) -> None:
        for converted in converter(message):
            writer.write(out, converted, t)
    return handle


def _transforms(message: Any) -> list[Transform]:
    return [Transform(frame_key(str(ts.header.frame_id)), frame_key(str(ts.child_frame_id)),
                      time_from_msg(ts.header.stamp), cv.transform_pose(ts.transform))
            for ts in message.transforms]


def _tf_reader(plan: _Plan, static: bool) -> Handler:
    def handle(writer: LogWriter, t: int, _data: bytes, message: Any) -> None:
        transforms = _transforms(message)
        for transform in transforms:
            plan.tf_buffer.add(transform, static=static)
        if not transforms:
            return
        now = max(tr.stamp_ns for tr in transforms)
        for tf_track in plan.tf_tracks:
            tf_track.track.note(plan.tf_buffer, [] if static else transforms)
            _write_poses(writer, tf_track, tf_track.track.ready(plan.tf_buffer, now), t)
    return handle


def _write_poses(writer: LogWriter, tf_track: _TfTrack, poses: list[StampedPose], t: int) -> None:
    target = tf_track.spec.target
    for pose in poses:
        if target_type(target) == "nav_msgs/msg/Odometry":
            message = cv.odometry_message(pose, tf_track.spec.child)
        else:
            message = cv.pose_message(pose)
        writer.write(target.value, message, t)
        tf_track.row.written += 1


# --- planning a whole import ------------------------------------------------------------------

def _plan_profile(plan: _Plan, planner: _Planner, profile: Profile,
                  groups: dict[tuple[str, str], list[SourceConnection]], keep_unmapped: bool,
                  bags: Sequence[Path]) -> None:
    present = {key for key, _ in groups}
    needed = profile.needed_topics
    if not any(topic in present for topic in needed):
        held = ", ".join(sorted(present)) or "no topics"
        raise NothingToImportError(
            f"{', '.join(str(b) for b in bags)}: none of the topics profile {profile.name!r} "
            f"needs ({', '.join(needed)}) are in the bags (they hold: {held})")
    rows: dict[tuple[str, str], _Topic] = {
        key: _Topic(key[0], key[1], connections, Action.SKIPPED) for key, connections in groups.items()}
    done: set[tuple[str, str]] = set()
    for mapping in profile.topics:
        for key in [k for k in rows if k[0] == mapping.source]:
            planner.mapped(rows[key], mapping.target.value)
            done.add(key)
    if profile.tf_poses:
        for static, names in ((False, profile.tf_topics), (True, profile.tf_static_topics)):
            for key in [k for k in rows if k[0] in names]:
                planner.tf(rows[key], static, key[0] in profile.keep)
                done.add(key)
        for spec in profile.tf_poses:
            row = _Topic(spec.label, "tf", [], Action.MAPPED, spec.target.value,
                         target_type(spec.target), note="composed from the TF tree")
            if not planner.claim(row, spec.target.value):
                row.action, row.reason = Action.SKIPPED, SkipReason.SHADOWED
            else:
                plan.claimed[spec.target.value] = spec.label
                plan.tf_tracks.append(_TfTrack(spec, PoseTrack(spec.parent, spec.child), row))
            plan.topics.append(row)
    for key, row in rows.items():
        if key in done:
            continue
        if key[0] in profile.keep or keep_unmapped or profile.keep_unmapped:
            planner.kept(row)
        else:
            row.skip(SkipReason.NOT_IN_PROFILE)
    plan.topics[:0] = list(rows.values())
    fed = set(plan.claimed)
    for target in dict.fromkeys(m.target.value for m in profile.topics):
        if target not in fed:
            sources = " | ".join(m.source for m in profile.topics if m.target.value == target)
            plan.topics.append(_Topic(sources, "", [], Action.MISSING, target,
                                      note="no source topic in the bags"))


def _plan_generic(plan: _Plan, planner: _Planner,
                  groups: dict[tuple[str, str], list[SourceConnection]]) -> None:
    targets = {t.value for t in IMPORT_TARGETS}
    for (topic, msgtype), connections in groups.items():
        row = _Topic(topic, msgtype, connections, Action.SKIPPED)
        if topic in targets:
            planner.mapped(row, topic)
        else:
            planner.kept(row)
        plan.topics.append(row)


# --- running ----------------------------------------------------------------------------------

def import_bags(bags: Sequence[Path], output: Path,
                options: ImportOptions | None = None) -> ImportSummary:
    """Import ``bags`` into the objnav log ``output``; the summary says what became of each topic."""
    options = options or ImportOptions()
    if not bags:
        raise BagError("no bags to import")
    check_output(output, overwrite=options.overwrite, inputs=bags)
    registry = TypeRegistry()
    plan = _Plan()
    planner = _Planner(plan, registry, ConvertOptions(options.depth_per_metre))
    profile = options.profile
    with open_bags(bags) as opened:
        groups = _group(opened)
        if not groups:
            raise NothingToImportError(f"{', '.join(str(b) for b in bags)}: the bags hold no topics")
        if profile is None:
            _plan_generic(plan, planner, groups)
        else:
            _plan_profile(plan, planner, profile, groups, options.keep_unmapped, bags)
        active = [c for bag in opened for c in bag.connections if id(c) in plan.consumers]
        with atomic_log(output, registry.target, options.writer) as writer:
            last_t = _copy(opened, active, plan, writer, options.progress)
            for tf_track in plan.tf_tracks:
                _write_poses(writer, tf_track, tf_track.track.ready(plan.tf_buffer, 0, final=True),
                             last_t)
                if tf_track.track.given_up:
                    tf_track.row.note += (f"; {tf_track.track.given_up} stamps without a pose "
                                          f"({tf_track.track.first_problem})")
                elif tf_track.row.written == 0:
                    tf_track.row.note += (f"; the TF tree never linked {tf_track.spec.parent} and "
                                          f"{tf_track.spec.child}")
            problems = _unconverted(plan)
            summary = ImportSummary(str(output), tuple(str(b) for b in bags),
                                    profile.name if profile else GENERIC_PROFILE,
                                    tuple(t.row() for t in plan.topics))
            if summary.written == 0:
                raise NothingToImportError(f"{output}: nothing imported ({_why_nothing(summary)})",
                                           summary)
            if problems and not options.allow_partial:
                raise IncompleteImportError(
                    f"{output}: not written: {'; '.join(problems)} (--allow-partial writes the "
                    "log without them)", summary)
            for problem in problems:
                log.warning("%s: %s", output, problem)
            extra = {"profile": summary.profile, "bags": ", ".join(summary.bags),
                     "bag_kinds": ", ".join(sorted({b.kind.value for b in opened}))}
            writer.add_run_metadata(RunMetadata(seed=0, target=options.target, source=SOURCE,
                                                extra=extra))
            writer.attach(Attachment(SUMMARY_ATTACHMENT, "application/json", summary.dumps()))
            if profile is not None:
                writer.attach(Attachment(PROFILE_ATTACHMENT, "application/toml",
                                         dump_profile(profile).encode()))
    return summary


def _unconverted(plan: _Plan) -> list[str]:
    """Mapped topics that gave the log nothing usable: none of their messages converted, or
    depth whose every image converted to zeros."""
    problems = []
    for topic in plan.topics:
        if topic.action is not Action.MAPPED or not topic.connections:
            continue
        if topic.written == 0 and topic.failed:
            why = topic.note.split("first failure: ", 1)[-1]
            problems.append(f"{topic.source} -> {topic.target}: none of its {topic.failed} "
                            f"messages converted ({why})")
        elif (isinstance(topic.converter, DepthConverter) and topic.converter.images
              and not topic.converter.with_readings):
            topic.note = "; ".join(n for n in (topic.note, "every image converted to zeros") if n)
            problems.append(f"{topic.source} -> {topic.target}: every one of its "
                            f"{topic.converter.images} depth images converted to zeros (no reading)")
    return problems


def _why_nothing(summary: ImportSummary) -> str:
    failing = [r for r in summary.rows if r.failed]
    if failing:
        return "; ".join(f"{r.source}: {r.failed} failed, {r.note}" for r in failing[:3])
    composed = [r for r in summary.rows_with(Action.MAPPED) if r.msgtype == "tf"]
    if composed:
        return "; ".join(f"{r.source}: {r.note}" for r in composed[:3])
    skipped = summary.rows_with(Action.SKIPPED)
    if skipped:
        return "; ".join(f"{r.source}: {r.reason.value if r.reason else ''} {r.note}".strip()
                         for r in skipped[:3])
    return "no messages"


def _copy(bags: Sequence[OpenBag], active: Sequence[SourceConnection], plan: _Plan,
          writer: LogWriter, progress: bool) -> int:
    from tqdm import tqdm

    last_t = 0
    total = sum(c.count for c in active)
    with tqdm(total=total, unit="msg", desc="import", leave=False,
              disable=None if progress else True) as bar:
        for connection, t, data in merged_messages(bags, active):
            last_t = t
            consumers = plan.consumers[id(connection)]
            message: Any = None
            if any(c.needs_decoding for c in consumers):
                try:
                    message = plan.decoders[id(connection)].decode(data)
                except Exception as err:  # rosbags' generated deserialisers fail in many ways
                    for consumer in consumers:
                        consumer.topic.fail(f"does not decode: {type(err).__name__}: {err}")
                    bar.update(1)
                    continue
            for consumer in consumers:
                before = writer.message_count
                try:
                    consumer.handle(writer, t, data, message)
                except BagError as err:  # a ConversionError: reported, never fatal
                    consumer.topic.fail(str(err))
                except OSError:  # the disk, not the message
                    raise
                except Exception as err:  # malformed messages break converters in many ways
                    consumer.topic.fail(f"{type(err).__name__}: {err}")
                if consumer.counts_writes:
                    consumer.topic.written += writer.message_count - before
            bar.update(1)
    return last_t
