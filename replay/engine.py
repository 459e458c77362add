"""The replay loop: feed a rebuilt brain (``replay.rebuild``) the logged inputs on the log's clock
and collect what it outputs. A replay from a start time feeds the inputs before it without
serialising what they produce, from the log's start or from the newest snapshot before it
(``replay.snapshot``), and collects only what comes from the start time on.

Replay is open loop: the logged images do not follow a changed brain's choices. What it output
is compared with the log by ``replay.verify`` and written as a log by ``replay.writing``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from objnav.brain import Brain
from objnav.episode import EpisodeConfig
from objnav.hashing import file_sha256
from objnav.messages import Topic
from objnav.messages.typestore import typestore
from replay.changes import Changes
from replay.modes import Nodes
from replay.reader import LogMessage, LogReader
from replay.realrun import RealRunConfig
from replay.rebuild import rebuild
from replay.snapshot import (
    SnapshotHeader,
    brain_key,
    latest_before,
    read_snapshot,
    write_snapshot,
)

log = logging.getLogger("replay")


NS_PER_S = 1_000_000_000


# Within one log time: what came before the policy's step, the odometry, what came after it.
_POLICY_TICK_ORDER: dict[str, int] = {Topic.ODOM: 1, Topic.SLAM_POSE: 2, Topic.SLAM_STATUS: 2,
                                      Topic.MAP: 2}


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
