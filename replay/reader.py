"""The log reader: typed, time-ordered, seekable; tolerant of truncated and damaged files.

Opens any ros2-profile MCAP (objnav's own, ``ros2 bag record``'s, rosbags'), lists what it holds
and iterates decoded messages in log-time order. Time windows and topic filters only load the
chunks that can hold matching messages. A file without a sound summary is scanned once and then
read the same way; its intact chunks are all there is to read, and the reader says so. Every chunk
is checked against its CRC when it is read: a damaged one is named and skipped, never decoded.
"""

from __future__ import annotations

import heapq
import io
import logging
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Self

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Message

from recorders.logwriter.metadata import RUN_METADATA, RunMetadata
from replay.decode import SUPPORTED_SCHEMA_ENCODINGS, MessageDecoder, SchemaError
from replay.errors import (
    DamagedLogError,
    DecodeError,
    LogNotFoundError,
    ReplayError,
    UnsupportedLogError,
)
from replay.index import ChunkInfo, FileSlice, LogIndex, LooseMessage, build_index
from replay.index import scan as scan_log
from replay.records import chunk_length_from_content, parse_chunk, parse_exact, read_record

log = logging.getLogger("replay")

SUPPORTED_PROFILES = ("ros2", "")
MESSAGE_ENCODING = "cdr"


@dataclass(frozen=True)
class TopicInfo:
    topic: str
    msgtype: str
    count: int
    message_encoding: str
    schema_encoding: str
    channel_ids: tuple[int, ...]

    def frequency_hz(self, duration_ns: int) -> float:
        return self.count / (duration_ns / 1e9) if duration_ns > 0 else 0.0


@dataclass(frozen=True)
class ChunkStats:
    count: int
    compressed_bytes: int
    uncompressed_bytes: int
    by_compression: dict[str, int]


@dataclass(frozen=True)
class LogSummary:
    path: Path
    size_bytes: int
    profile: str
    library: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    attachments: tuple[tuple[str, str, int], ...]  # (name, media type, bytes)
    metadata: dict[str, dict[str, str]]
    chunks: ChunkStats
    indexed: bool
    truncated: bool
    damaged_chunks: int
    dropped_messages: int
    trailing: str | None  # what follows the footer, when something does

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns) if self.message_count else 0


@dataclass(frozen=True)
class LogMessage:
    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    channel_id: int
    data: bytes
    message: Any = None  # the decoded message, when decoding was asked for


class LogReader:
    """Reads one log. Use as a context manager, or call ``close()``."""

    def __init__(self, path: str | os.PathLike[str], *, check_encodings: bool = True,
                 scan: bool = False, quiet: bool = False, offset: int = 0) -> None:
        """Open ``path``; ``scan`` ignores the summary and indexes the file by reading it.

        ``offset`` reads the log that starts at that byte of the file (one appended to another).
        What was found damaged is in ``warnings`` and, unless ``quiet``, logged as one warning.
        """
        self.path = resolve_log_path(Path(path))
        self.quiet = quiet
        try:
            self._stream: IO[bytes] = open(self.path, "rb")  # noqa: SIM115  # closed by close()
        except OSError as err:
            raise ReplayError(f"{self.path}: cannot read: {err.strerror}") from None
        if offset:
            self._stream = io.BufferedReader(FileSlice(self._stream, offset))
        try:
            self.index: LogIndex = (scan_log(self.path, self._stream) if scan
                                    else build_index(self.path, self._stream))
            if check_encodings:
                self.check_supported()
        except BaseException:
            self._stream.close()
            raise
        self._decoder = MessageDecoder(self.index.schemas)
        self.warnings: list[str] = self._describe_damage()
        if self.warnings and not quiet:
            log.warning("%s: %s", self.path, "; ".join(self.warnings))

    # --- what is in the log -------------------------------------------------------------------

    def check_supported(self) -> None:
        profile = self.index.header.profile
        if profile not in SUPPORTED_PROFILES:
            raise UnsupportedLogError(f"{self.path}: MCAP profile {profile!r}; objnav reads "
                                      "ros2-profile logs")
        for channel in sorted(self.index.channels.values(), key=lambda c: c.id):
            if channel.message_encoding != MESSAGE_ENCODING:
                raise UnsupportedLogError(
                    f"{self.path}: topic {channel.topic} is encoded as "
                    f"{channel.message_encoding!r}, not {MESSAGE_ENCODING!r}")
            schema = self.index.schemas.get(channel.schema_id)
            if schema is not None and schema.data and schema.encoding not in SUPPORTED_SCHEMA_ENCODINGS:
                raise UnsupportedLogError(
                    f"{self.path}: topic {channel.topic} has a schema encoded as "
                    f"{schema.encoding!r}, not {' or '.join(SUPPORTED_SCHEMA_ENCODINGS)}")

    def _describe_damage(self) -> list[str]:
        """What is wrong with the log, one phrase each (without the path)."""
        index = self.index
        notes: list[str] = []
        if not index.from_summary and (not index.complete or index.damaged_chunks
                                       or index.skipped or index.dropped):
            where = (f"truncated at byte {index.truncated_at} of {index.file_size}"
                     if index.truncated_at is not None else "no sound summary")
            notes.append(f"{where}; read {len(index.chunks)} intact chunks "
                         f"({index.message_count} messages) by scanning")
        for offset, why in index.damaged_chunks:
            notes.append(f"chunk at byte {offset} skipped: {why}")
        for skipped in index.skipped:
            notes.append(f"bytes {skipped.start} to {skipped.end} hold no readable record")
        if index.dropped:
            notes.append(f"{index.dropped_count} messages dropped: the channel records of "
                         f"channel {', '.join(map(str, index.dropped))} are lost")
        if index.summary_problems:
            notes.append(f"summary not used ({'; '.join(index.summary_problems)}): read by "
                         "scanning")
        if index.trailing is not None:
            notes.append(index.trailing.describe() + " (not read; objnav log recover saves "
                         "what they hold)" if index.trailing.is_log else " (not read)")
        notes.extend(index.problems)
        return notes

    def topics(self) -> tuple[TopicInfo, ...]:
        by_topic: dict[str, list[Channel]] = {}
        for channel in self.index.channels.values():
            by_topic.setdefault(channel.topic, []).append(channel)
        infos = []
        for topic in sorted(by_topic):
            channels = sorted(by_topic[topic], key=lambda c: c.id)
            first = channels[0]
            schema = self.index.schemas.get(first.schema_id)
            infos.append(TopicInfo(
                topic=topic,
                msgtype=schema.name if schema else "",
                count=sum(self.index.message_counts.get(c.id, 0) for c in channels),
                message_encoding=first.message_encoding,
                schema_encoding=schema.encoding if schema else "",
                channel_ids=tuple(c.id for c in channels),
            ))
        return tuple(infos)

    def metadata(self) -> dict[str, dict[str, str]]:
        """Metadata records by name (a later record of the same name wins)."""
        return {m.name: dict(m.metadata) for m in self.index.metadata}

    def run_metadata(self) -> RunMetadata | None:
        record = self.metadata().get(RUN_METADATA)
        if record is None:
            return None
        try:
            return RunMetadata.from_record(record)
        except ValueError as err:
            raise DamagedLogError(f"{self.path}: {err}") from None

    def summary(self) -> LogSummary:
        index = self.index
        by_compression: dict[str, int] = {}
        for chunk in index.chunks:
            name = chunk.compression or "none"
            by_compression[name] = by_compression.get(name, 0) + 1
        return LogSummary(
            path=self.path,
            size_bytes=index.file_size,
            profile=index.header.profile,
            library=index.header.library,
            start_ns=index.start_ns,
            end_ns=index.end_ns,
            message_count=index.message_count,
            topics=self.topics(),
            attachments=tuple((a.name, a.media_type, a.size) for a in index.attachments),
            metadata=self.metadata(),
            chunks=ChunkStats(
                count=len(index.chunks),
                compressed_bytes=sum(c.compressed_size for c in index.chunks),
                uncompressed_bytes=sum(c.uncompressed_size for c in index.chunks),
                by_compression=dict(sorted(by_compression.items())),
            ),
            indexed=index.from_summary,
            truncated=index.truncated_at is not None,
            damaged_chunks=len(index.damaged_chunks),
            dropped_messages=index.dropped_count,
            trailing=index.trailing.describe() if index.trailing is not None else None,
        )

    # --- attachments --------------------------------------------------------------------------

    def attachments(self) -> Iterator[Attachment]:
        """The attachments whose CRC checks; a damaged one is skipped with a warning."""
        for info in self.index.attachments:
            try:
                opcode, body = read_record(self._stream, info.offset, self.index.file_size,
                                           info.length)
                if opcode != Opcode.ATTACHMENT:
                    raise McapError("the attachment index points at a record that is no "
                                    "attachment")
                attachment: Attachment = parse_exact(Opcode.ATTACHMENT, body)
            except McapError as err:
                note = f"attachment {info.name!r} at byte {info.offset} skipped: {err}"
                self.warnings.append(note)
                if not self.quiet:
                    log.warning("%s: %s", self.path, note)
                continue
            yield attachment

    def attachment(self, name: str) -> bytes | None:
        for attachment in self.attachments():
            if attachment.name == name:
                return bytes(attachment.data)
        return None

    # --- messages -----------------------------------------------------------------------------

    def _read(self, offset: int, length: int | None = None) -> tuple[int, bytes]:
        try:
            return read_record(self._stream, offset, self.index.file_size, length)
        except McapError as err:
            raise DamagedLogError(f"{self.path}: {err}") from None

    def _channel_ids(self, topics: Iterable[str] | None) -> set[int] | None:
        if topics is None:
            return None
        wanted = set(topics)
        return {c.id for c in self.index.channels.values() if c.topic in wanted}

    def raw_messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                     end_ns: int | None = None) -> Iterator[LogMessage]:
        """Messages in log-time order, not decoded; ``start_ns`` inclusive, ``end_ns`` exclusive.

        Ties in log time keep file order, so the order is the same on every read.
        """
        channel_ids = self._channel_ids(topics)
        blocks: list[tuple[int, int, int, int, Any]] = []
        for chunk in self.index.chunks:
            if start_ns is not None and chunk.end_ns < start_ns:
                continue
            if end_ns is not None and chunk.start_ns >= end_ns:
                continue
            if (channel_ids is not None and chunk.channel_ids is not None
                    and not (chunk.channel_ids & channel_ids)):
                continue
            blocks.append((chunk.start_ns, chunk.offset, -1, 0, chunk))
        for loose in self.index.loose_messages:
            if channel_ids is not None and loose.channel_id not in channel_ids:
                continue
            if not _in_window(loose.log_time_ns, start_ns, end_ns):
                continue
            blocks.append((loose.log_time_ns, loose.offset, -1, 0, loose))
        heapq.heapify(blocks)
        # Entries: (time, block offset, 0 for messages / -1 for unopened blocks, index, item)
        while blocks:
            _, offset, kind, _, item = heapq.heappop(blocks)
            if kind == 0:
                if item is not None:
                    yield item
            elif isinstance(item, ChunkInfo):
                for position, message in enumerate(self._chunk_messages(item)):
                    if channel_ids is not None and message.channel_id not in channel_ids:
                        continue
                    if not _in_window(message.log_time, start_ns, end_ns):
                        continue
                    heapq.heappush(blocks, (message.log_time, offset, 0, position,
                                            self._log_message(message)))
            else:
                assert isinstance(item, LooseMessage)
                _opcode, body = self._read(item.offset)
                message = Message.read(ReadDataStream(io.BytesIO(body)), len(body))
                heapq.heappush(blocks, (message.log_time, offset, 0, 0, self._log_message(message)))

    def _chunk_messages(self, chunk: ChunkInfo) -> list[Message]:
        """The chunk's messages; none, with a warning, when it is damaged. The index's length
        is tried first, then the record's own, then the one its content gives (any of the
        first two may be the damaged one; the CRC tells)."""
        first: McapError | None = None
        own = chunk_length_from_content(self._stream, chunk.offset, self.index.file_size)
        for length in dict.fromkeys((chunk.length, None, own)):
            try:
                records = self._chunk_records(chunk.offset, length)
            except McapError as err:
                first = first or err
                continue
            return [r for r in records if isinstance(r, Message)]
        self._skip_damaged(chunk.offset, str(first))
        return []

    def _chunk_records(self, offset: int, length: int | None) -> list[object]:
        opcode, body = read_record(self._stream, offset, self.index.file_size, length)
        if opcode != Opcode.CHUNK:
            raise McapError("the chunk index points at a record that is no chunk")
        return parse_chunk(body, validate_crc=True)[1]

    def _skip_damaged(self, offset: int, why: str) -> None:
        if any(o == offset for o, _ in self.index.damaged_chunks):
            return
        self.index.damaged_chunks.append((offset, why))
        note = f"chunk at byte {offset} skipped: {why}"
        self.warnings.append(note)
        if not self.quiet:
            log.warning("%s: %s (objnav log recover saves the rest)", self.path, note)

    def _log_message(self, message: Message) -> LogMessage | None:
        """The message with its topic; None when its channel record is lost."""
        channel = self.index.channels.get(message.channel_id)
        if channel is None:
            return None
        schema = self.index.schemas.get(channel.schema_id)
        return LogMessage(
            topic=channel.topic,
            msgtype=schema.name if schema else "",
            log_time_ns=message.log_time,
            publish_time_ns=message.publish_time,
            sequence=message.sequence,
            channel_id=message.channel_id,
            data=bytes(message.data),
        )

    def decode(self, message: LogMessage) -> Any:
        """The decoded message object of ``message``."""
        channel = self.index.channels[message.channel_id]
        try:
            return self._decoder.decode(channel.schema_id, message.data)
        except SchemaError as err:
            raise DecodeError(f"{self.path}: topic {message.topic}: {err}") from None
        except (struct.error, IndexError, ValueError, UnicodeDecodeError, AssertionError) as err:
            raise DecodeError(f"{self.path}: topic {message.topic}: message at log time "
                              f"{message.log_time_ns} does not decode as {message.msgtype}: "
                              f"{err or type(err).__name__}") from None
        except Exception as err:  # rosbags' generated deserialisers can fail in other ways
            raise DecodeError(f"{self.path}: topic {message.topic}: message at log time "
                              f"{message.log_time_ns} does not decode as {message.msgtype}: "
                              f"{type(err).__name__}: {err}") from None

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[LogMessage]:
        """Decoded messages in log-time order (see ``raw_messages`` for the window)."""
        for message in self.raw_messages(topics, start_ns, end_ns):
            yield LogMessage(message.topic, message.msgtype, message.log_time_ns,
                             message.publish_time_ns, message.sequence, message.channel_id,
                             message.data, self.decode(message))

    # --- life cycle ---------------------------------------------------------------------------

    @property
    def stream(self) -> IO[bytes]:
        """The open file (for checks that read records directly)."""
        return self._stream

    def close(self) -> None:
        self._stream.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def resolve_log_path(path: Path) -> Path:
    """``path`` itself, or the one .mcap file inside a ROS 2 bag directory."""
    if not path.exists():
        raise LogNotFoundError(f"{path}: no such file")
    if not path.is_dir():
        return path
    files = sorted(path.glob("*.mcap"))
    if len(files) == 1:
        return files[0]
    if not files:
        raise ReplayError(f"{path}: is a directory with no .mcap file (a sqlite3 bag? convert "
                          "it with objnav import)")
    raise ReplayError(f"{path}: holds {len(files)} .mcap files (a split bag); give one of them: "
                      f"{', '.join(f.name for f in files[:4])}")


def _in_window(t: int, start_ns: int | None, end_ns: int | None) -> bool:
    return (start_ns is None or t >= start_ns) and (end_ns is None or t < end_ns)
