"""Logs rewritten message by message, for tests that need a log as it was recorded before a
change, or with one topic altered."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from recorders.logwriter import Attachment, LogWriter
from replay.reader import LogMessage, LogReader

# The new bytes of a message, or None to leave it out.
Rewrite = Callable[[LogMessage], bytes | None]


def rewritten(source: Path, destination: Path, rewrite: Rewrite) -> Path:
    """``source`` copied to ``destination`` with its attachments and metadata, each message's
    data as ``rewrite`` gives it."""
    with LogReader(source) as reader, LogWriter(destination) as writer:
        for attachment in reader.attachments():
            writer.attach(Attachment(attachment.name, attachment.media_type,
                                     bytes(attachment.data)))
        for name, metadata in reader.metadata().items():
            writer.add_metadata(name, metadata)
        for message in reader.raw_messages():
            data = rewrite(message)
            if data is not None:
                writer.write_serialized(message.topic, message.msgtype, data,
                                        message.log_time_ns)
    return destination


def without_topic(source: Path, destination: Path, topic: str) -> Path:
    """``source`` rewritten without ``topic``, as a log recorded before the topic existed."""
    return rewritten(source, destination,
                     lambda message: None if message.topic == topic else bytes(message.data))
