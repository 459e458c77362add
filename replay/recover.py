"""Saving what can be read from a damaged or truncated log into a valid, indexed one.

Every intact chunk is saved: the scan resynchronises after damage and uses a sound summary's
chunk index (``replay.index``). A log appended after the footer (``cat a.mcap b.mcap``) is read
as a log of its own and its messages saved too, on the same channels where topic, encoding and
schema agree.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Schema
from mcap.writer import Writer

from objnav import __version__ as objnav_version
from recorders.logwriter.options import Compression
from replay.atomic import atomic_output, check_output
from replay.errors import ReplayError
from replay.index import LogIndex
from replay.reader import LogReader

ChannelKey = tuple[str, str, str, str, bytes, tuple[tuple[str, str], ...]]


@dataclass(frozen=True)
class SegmentReport:
    """What was read from one log of the file (one, unless logs were concatenated)."""

    offset: int  # where the log starts in the file
    messages_saved: int
    chunks_read: int
    chunks_damaged: int
    bytes_skipped: int  # in ranges that held no readable record
    dropped: dict[int, int]  # channel id -> messages whose channel record is lost
    truncated_at: int | None  # in the file's offsets
    notes: tuple[str, ...] = ()  # what else the scan found wrong


@dataclass(frozen=True)
class RecoverReport:
    source: Path
    output: Path
    source_size: int
    segments: tuple[SegmentReport, ...]
    attachments_saved: int
    metadata_saved: int
    trailing_junk: int = 0  # bytes after the last footer that are no log
    attachments_damaged: int = 0

    @property
    def messages_saved(self) -> int:
        return sum(s.messages_saved for s in self.segments)

    @property
    def messages_dropped(self) -> int:
        return sum(sum(s.dropped.values()) for s in self.segments)

    @property
    def chunks_read(self) -> int:
        return sum(s.chunks_read for s in self.segments)

    @property
    def chunks_damaged(self) -> int:
        return sum(s.chunks_damaged for s in self.segments)

    @property
    def bytes_skipped(self) -> int:
        return sum(s.bytes_skipped for s in self.segments)

    @property
    def truncated_at(self) -> int | None:
        return self.segments[-1].truncated_at

    @property
    def bytes_unread(self) -> int:
        return 0 if self.truncated_at is None else self.source_size - self.truncated_at


@dataclass
class _Output:
    writer: Writer
    schemas: dict[tuple[str, str, bytes], int] = field(default_factory=dict)
    channels: dict[ChannelKey, int] = field(default_factory=dict)
    attachments: int = 0
    attachments_damaged: int = 0
    metadata: int = 0

    def channel(self, channel: Channel, schema: Schema | None) -> int:
        name, encoding, data = ((schema.name, schema.encoding, bytes(schema.data))
                                if schema is not None else ("", "", b""))
        key = (channel.topic, channel.message_encoding, name, encoding, data,
               tuple(sorted(channel.metadata.items())))
        found = self.channels.get(key)
        if found is None:
            schema_id = 0
            if schema is not None:
                schema_id = self.schemas.get((name, encoding, data), 0)
                if not schema_id:
                    schema_id = self.writer.register_schema(name, encoding, data)
                    self.schemas[(name, encoding, data)] = schema_id
            found = self.writer.register_channel(channel.topic, channel.message_encoding,
                                                 schema_id, dict(channel.metadata))
            self.channels[key] = found
        return found


def recover(source: str | os.PathLike[str], output: str | os.PathLike[str], *,
            overwrite: bool = False, compression: Compression = Compression.ZSTD) -> RecoverReport:
    """Write every message readable from ``source`` to a new log at ``output``."""
    src, dst = Path(source), Path(output)
    if dst.exists() and src.exists() and dst.resolve() == src.resolve():
        raise ReplayError(f"{dst}: is the log being recovered; choose another output")
    check_output(dst, overwrite=overwrite)
    with LogReader(src, scan=True, check_encodings=False, quiet=True) as first, \
            atomic_output(dst, overwrite=overwrite) as stream:
        writer = Writer(stream, compression=compression.mcap_type)
        writer.start(profile=first.index.header.profile,
                     library=f"objnav/{objnav_version} log recover")
        out = _Output(writer)
        segments = [_copy_log(first, 0, out)]
        trailing, base = first.index.trailing, 0
        while trailing is not None and trailing.is_log:
            try:
                reader = LogReader(src, scan=True, check_encodings=False, quiet=True,
                                   offset=base + trailing.offset)
            except ReplayError:  # its header is too damaged to read: the rest is lost
                break
            base += trailing.offset
            with reader:
                segments.append(_copy_log(reader, base, out))
                trailing = reader.index.trailing
        writer.finish()
        size = first.index.file_size
    return RecoverReport(src, dst, size, tuple(segments), out.attachments, out.metadata,
                         trailing.size if trailing is not None else 0, out.attachments_damaged)


def _copy_log(reader: LogReader, base: int, out: _Output) -> SegmentReport:
    """Everything readable of one log into ``out``."""
    index = reader.index
    saved = _copy_messages(reader, out)
    copied = 0
    for attachment in reader.attachments():
        out.writer.add_attachment(attachment.create_time, attachment.log_time, attachment.name,
                                  attachment.media_type, attachment.data)
        copied += 1
    out.attachments += copied
    out.attachments_damaged += len(index.attachments) - copied
    for record in index.metadata:
        out.writer.add_metadata(record.name, dict(record.metadata))
        out.metadata += 1
    return _segment(index, base, saved)


def _copy_messages(reader: LogReader, out: _Output) -> int:
    index = reader.index
    ids = {old: out.channel(channel, index.schemas.get(channel.schema_id))
           for old, channel in sorted(index.channels.items())}
    saved = 0
    for message in reader.raw_messages():
        out.writer.add_message(ids[message.channel_id], message.log_time_ns, message.data,
                               message.publish_time_ns, message.sequence)
        saved += 1
    return saved


def _segment(index: LogIndex, base: int, saved: int) -> SegmentReport:
    return SegmentReport(
        offset=base,
        messages_saved=saved,
        chunks_read=len(index.chunks),
        chunks_damaged=len(index.damaged_chunks),
        bytes_skipped=sum(s.end - s.start for s in index.skipped),
        dropped=dict(index.dropped),
        truncated_at=None if index.truncated_at is None else base + index.truncated_at,
        notes=tuple([f"summary not used: {p}" for p in index.summary_problems] + index.problems),
    )
