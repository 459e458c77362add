"""The log a replay writes: its outputs merged with the logged topics it carries, the source's
attachments and metadata, the configuration and model the brain was built from, and an
``objnav.replay`` record of what was changed."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from objnav.hashing import file_sha256
from objnav.messages import Role, topics_with_role
from replay.engine import ReplayResult
from replay.errors import ReplayError
from replay.modes import Nodes
from replay.reader import LogReader
from replay.realrun import (
    REAL_COPIED,
    REALRUN_ATTACHMENT,
)
from replay.rebuild import LOGGED_BY_POLICY_REPLAY, MODEL_ATTACHMENT, present_topics

REPLAY_METADATA = "objnav.replay"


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
    from recorders.logwriter import Attachment, LogWriter
    from recorders.logwriter.writer import LogExistsError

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
