"""Saving what can be read from a damaged or truncated log into a valid, indexed one."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import Writer

from objnav import __version__ as objnav_version
from recorders.mcap.options import Compression
from replay.atomic import atomic_output, check_output
from replay.errors import ReplayError
from replay.reader import LogReader


@dataclass(frozen=True)
class RecoverReport:
    source: Path
    output: Path
    messages_saved: int
    chunks_read: int
    chunks_damaged: int
    attachments_saved: int
    metadata_saved: int
    truncated_at: int | None
    source_size: int

    @property
    def bytes_unread(self) -> int:
        return 0 if self.truncated_at is None else self.source_size - self.truncated_at


def recover(source: str | os.PathLike[str], output: str | os.PathLike[str], *,
            overwrite: bool = False, compression: Compression = Compression.ZSTD) -> RecoverReport:
    """Write every message readable from ``source`` to a new log at ``output``."""
    src, dst = Path(source), Path(output)
    if dst.exists() and src.exists() and dst.resolve() == src.resolve():
        raise ReplayError(f"{dst}: is the log being recovered; choose another output")
    check_output(dst, overwrite=overwrite)
    with LogReader(src, scan=True, check_encodings=False, quiet=True) as reader:
        index = reader.index
        with atomic_output(dst, overwrite=overwrite) as stream:
            writer = Writer(stream, compression=compression.mcap_type)
            writer.start(profile=index.header.profile,
                         library=f"objnav/{objnav_version} log recover")
            schema_ids: dict[int, int] = {}
            for old_id, schema in sorted(index.schemas.items()):
                schema_ids[old_id] = writer.register_schema(schema.name, schema.encoding,
                                                            schema.data)
            channel_ids: dict[int, int] = {}
            for old_id, channel in sorted(index.channels.items()):
                channel_ids[old_id] = writer.register_channel(
                    channel.topic, channel.message_encoding,
                    schema_ids.get(channel.schema_id, 0), dict(channel.metadata))
            saved = 0
            for message in reader.raw_messages():
                new_channel = channel_ids.get(message.channel_id)
                if new_channel is None:
                    continue  # its channel record was in a lost part of the file
                writer.add_message(new_channel, message.log_time_ns, message.data,
                                   message.publish_time_ns, message.sequence)
                saved += 1
            attachments = 0
            for attachment in reader.attachments():
                writer.add_attachment(attachment.create_time, attachment.log_time,
                                      attachment.name, attachment.media_type, attachment.data)
                attachments += 1
            for record in index.metadata:
                writer.add_metadata(record.name, dict(record.metadata))
            writer.finish()
    return RecoverReport(
        source=src,
        output=dst,
        messages_saved=saved,
        chunks_read=len(index.chunks),
        chunks_damaged=len(index.damaged_chunks),
        attachments_saved=attachments,
        metadata_saved=len(index.metadata),
        truncated_at=index.truncated_at,
        source_size=index.file_size,
    )
