"""Where everything in a log is: built from the summary section, or by scanning the file.

A complete log is indexed from its summary without reading the data section. A truncated or
damaged one is scanned record by record: one chunk in memory at a time, damaged chunks noted
and left out, the scan stopping at the first incomplete record.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from replay.errors import NotAnMcapError

MAGIC = b"\x89MCAP0\r\n"
RECORD_PREFIX = 9  # opcode (1) + length (8)
FOOTER_RECORD = RECORD_PREFIX + 8 + 8 + 4


@dataclass(frozen=True)
class ChunkInfo:
    offset: int  # of the chunk record
    length: int  # of the whole record
    start_ns: int
    end_ns: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    channel_ids: frozenset[int] | None = None  # None: unknown (no message index)


@dataclass(frozen=True)
class LooseMessage:
    """A message record outside any chunk (unchunked writers)."""

    offset: int
    length: int
    channel_id: int
    log_time_ns: int


@dataclass(frozen=True)
class AttachmentInfo:
    offset: int
    length: int
    name: str
    media_type: str
    log_time_ns: int
    create_time_ns: int
    size: int


@dataclass
class LogIndex:
    path: Path
    file_size: int
    header: Header
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunks: list[ChunkInfo] = field(default_factory=list)
    loose_messages: list[LooseMessage] = field(default_factory=list)
    attachments: list[AttachmentInfo] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    message_counts: dict[int, int] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    from_summary: bool = False
    complete: bool = True  # the file ends with a footer and magic
    truncated_at: int | None = None
    damaged_chunks: list[tuple[int, str]] = field(default_factory=list)  # (offset, why)
    problems: list[str] = field(default_factory=list)
    footer: Footer | None = None
    data_end: DataEnd | None = None
    data_end_offset: int | None = None
    footer_offset: int | None = None

    @property
    def message_count(self) -> int:
        return sum(self.message_counts.values())


def check_magic(path: Path, stream: IO[bytes], file_size: int) -> None:
    if file_size == 0:
        raise NotAnMcapError(f"{path}: empty file (0 bytes), not an MCAP log")
    stream.seek(0)
    head = stream.read(len(MAGIC))
    if head != MAGIC:
        if file_size < len(MAGIC) and MAGIC.startswith(head):
            raise NotAnMcapError(f"{path}: truncated to {file_size} bytes, inside the MCAP magic")
        raise NotAnMcapError(f"{path}: not an MCAP file (starts with {head[:8]!r})")


def has_footer(stream: IO[bytes], file_size: int) -> bool:
    if file_size < 2 * len(MAGIC) + FOOTER_RECORD:
        return False
    stream.seek(file_size - len(MAGIC))
    if stream.read(len(MAGIC)) != MAGIC:
        return False
    stream.seek(file_size - len(MAGIC) - FOOTER_RECORD)
    return stream.read(1) == bytes([Opcode.FOOTER])


def read_header(path: Path, stream: IO[bytes], file_size: int) -> Header:
    stream.seek(len(MAGIC))
    prefix = stream.read(RECORD_PREFIX)
    if len(prefix) < RECORD_PREFIX:
        raise NotAnMcapError(f"{path}: truncated to {file_size} bytes, before the header record")
    opcode, length = struct.unpack("<BQ", prefix)
    if opcode != Opcode.HEADER:
        raise NotAnMcapError(f"{path}: no header record after the magic (opcode {opcode:#x})")
    if len(MAGIC) + RECORD_PREFIX + length > file_size:
        raise NotAnMcapError(f"{path}: truncated inside the header record")
    header: Header = Header.read(ReadDataStream(io.BytesIO(stream.read(length))))
    return header


def build_index(path: Path, stream: IO[bytes], *, validate_crcs: bool = True) -> LogIndex:
    """Index from the summary where the file has a sound one, by scanning otherwise."""
    stream.seek(0, io.SEEK_END)
    file_size = stream.tell()
    check_magic(path, stream, file_size)
    header = read_header(path, stream, file_size)
    if has_footer(stream, file_size):
        index = _index_from_summary(path, stream, file_size, header)
        if index is not None:
            return index
    return scan(path, stream, header=header, validate_crcs=validate_crcs)


def _index_from_summary(path: Path, stream: IO[bytes], file_size: int,
                        header: Header) -> LogIndex | None:
    try:
        stream.seek(0)
        reader = SeekingReader(stream)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            return None
        if summary.chunk_indexes and not summary.channels:
            return None
        if summary.statistics.message_count and not summary.chunk_indexes:
            return None  # unchunked messages: only a scan finds them
        metadata = list(reader.iter_metadata())
        stream.seek(file_size - len(MAGIC) - FOOTER_RECORD + RECORD_PREFIX)
        footer = Footer.read(ReadDataStream(stream))
    except (McapError, struct.error, ValueError, KeyError, EOFError):
        return None
    stats = summary.statistics
    chunks = [
        ChunkInfo(
            offset=ci.chunk_start_offset,
            length=ci.chunk_length,
            start_ns=ci.message_start_time,
            end_ns=ci.message_end_time,
            compression=ci.compression,
            compressed_size=ci.compressed_size,
            uncompressed_size=ci.uncompressed_size,
            channel_ids=frozenset(ci.message_index_offsets) or None,
        )
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    ]
    attachments = [
        AttachmentInfo(a.offset, a.length, a.name, a.media_type, a.log_time, a.create_time,
                       a.data_size)
        for a in summary.attachment_indexes
    ]
    return LogIndex(
        path=path,
        file_size=file_size,
        header=header,
        schemas=dict(summary.schemas),
        channels=dict(summary.channels),
        chunks=chunks,
        attachments=attachments,
        metadata=metadata,
        message_counts=dict(stats.channel_message_counts),
        start_ns=stats.message_start_time,
        end_ns=stats.message_end_time,
        from_summary=True,
        complete=True,
        footer=footer,
    )


def decompress_chunk(chunk: Chunk) -> bytes:
    try:
        if chunk.compression == "zstd":
            import zstandard

            return bytes(zstandard.decompress(chunk.data, chunk.uncompressed_size))
        if chunk.compression == "lz4":
            import lz4.frame

            return bytes(lz4.frame.decompress(chunk.data))
    except Exception as err:  # zstandard.ZstdError, lz4's RuntimeError: damaged data
        raise McapError(f"{chunk.compression} data does not decompress: {err}") from None
    if chunk.compression == "":
        return bytes(chunk.data)
    raise McapError(f"unsupported chunk compression {chunk.compression!r}")


def read_record(stream: IO[bytes], offset: int) -> tuple[int, bytes]:
    """The opcode and body of the record at ``offset``."""
    stream.seek(offset)
    prefix = stream.read(RECORD_PREFIX)
    if len(prefix) < RECORD_PREFIX:
        raise McapError(f"record at byte {offset} is cut short")
    opcode, length = struct.unpack("<BQ", prefix)
    body = stream.read(length)
    if len(body) < length:
        raise McapError(f"record at byte {offset} is cut short")
    return opcode, body


def parse_chunk(body: bytes, *, validate_crc: bool) -> tuple[Chunk, list[object]]:
    """The chunk record and the records inside it; raises McapError when damaged."""
    chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    data = decompress_chunk(chunk)
    if len(data) != chunk.uncompressed_size:
        raise McapError(f"chunk decompresses to {len(data)} bytes, its record says "
                        f"{chunk.uncompressed_size}")
    if validate_crc and chunk.uncompressed_crc != 0 and zlib.crc32(data) != chunk.uncompressed_crc:
        raise McapError("chunk CRC mismatch")
    plain = Chunk(
        compression="",
        data=data,
        message_start_time=chunk.message_start_time,
        message_end_time=chunk.message_end_time,
        uncompressed_crc=chunk.uncompressed_crc,
        uncompressed_size=chunk.uncompressed_size,
    )
    try:
        records: list[object] = list(breakup_chunk(plain, validate_crc=False))
    except (struct.error, EOFError, UnicodeDecodeError) as err:
        raise McapError(f"chunk records do not parse: {err}") from None
    except McapError:
        raise
    except Exception as err:  # a corrupt chunk can make the record parser fail in any way
        raise McapError(f"chunk records do not parse: {err}") from None
    return chunk, records


def _read_attachment_info(stream: IO[bytes], offset: int, length: int) -> AttachmentInfo:
    stream.seek(offset + RECORD_PREFIX)
    head = ReadDataStream(io.BytesIO(stream.read(min(length, 1 << 16))))
    log_time = head.read8()
    create_time = head.read8()
    name = head.read_prefixed_string()
    media_type = head.read_prefixed_string()
    size = head.read8()
    return AttachmentInfo(offset, RECORD_PREFIX + length, name, media_type, log_time,
                          create_time, size)


def scan(path: Path, stream: IO[bytes], *, header: Header | None = None,
         validate_crcs: bool = True) -> LogIndex:
    """Index a log by reading it from the start; tolerant of truncation and damaged chunks."""
    stream.seek(0, io.SEEK_END)
    file_size = stream.tell()
    check_magic(path, stream, file_size)
    if header is None:
        header = read_header(path, stream, file_size)
    index = LogIndex(path=path, file_size=file_size, header=header, complete=False)
    counts: Counter[int] = Counter()
    start: int | None = None
    end: int | None = None

    def note_time(t: int) -> None:
        nonlocal start, end
        start = t if start is None else min(start, t)
        end = t if end is None else max(end, t)

    offset = len(MAGIC)
    while True:
        stream.seek(offset)
        prefix = stream.read(RECORD_PREFIX)
        if len(prefix) < RECORD_PREFIX:
            index.truncated_at = offset
            break
        opcode, length = struct.unpack("<BQ", prefix)
        if offset + RECORD_PREFIX + length > file_size:
            index.truncated_at = offset
            break
        if opcode == Opcode.CHUNK:
            body = stream.read(length)
            try:
                chunk, records = parse_chunk(body, validate_crc=validate_crcs)
            except McapError as err:
                index.damaged_chunks.append((offset, str(err)))
            else:
                channel_ids: set[int] = set()
                for record in records:
                    if isinstance(record, Schema):
                        index.schemas.setdefault(record.id, record)
                    elif isinstance(record, Channel):
                        index.channels.setdefault(record.id, record)
                    elif isinstance(record, Message):
                        counts[record.channel_id] += 1
                        channel_ids.add(record.channel_id)
                        note_time(record.log_time)
                index.chunks.append(ChunkInfo(
                    offset=offset,
                    length=RECORD_PREFIX + length,
                    start_ns=chunk.message_start_time,
                    end_ns=chunk.message_end_time,
                    compression=chunk.compression,
                    compressed_size=len(chunk.data),
                    uncompressed_size=chunk.uncompressed_size,
                    channel_ids=frozenset(channel_ids),
                ))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA, Opcode.DATA_END,
                        Opcode.FOOTER, Opcode.HEADER):
            record = ReadDataStream(io.BytesIO(stream.read(length)))
            try:
                if opcode == Opcode.SCHEMA:
                    schema = Schema.read(record)
                    index.schemas.setdefault(schema.id, schema)
                elif opcode == Opcode.CHANNEL:
                    channel = Channel.read(record)
                    index.channels.setdefault(channel.id, channel)
                elif opcode == Opcode.METADATA:
                    index.metadata.append(Metadata.read(record))
                elif opcode == Opcode.DATA_END:
                    index.data_end = DataEnd.read(record)
                    index.data_end_offset = offset
                elif opcode == Opcode.FOOTER:
                    index.footer = Footer.read(record)
                    index.footer_offset = offset
            except (McapError, struct.error, UnicodeDecodeError) as err:
                index.problems.append(f"record at byte {offset} (opcode {opcode:#x}) does not "
                                      f"parse: {err}")
        elif opcode == Opcode.MESSAGE:
            head = stream.read(min(length, 22))
            if len(head) == 22:
                channel_id, _seq, log_time, _pub = struct.unpack("<HIQQ", head)
                index.loose_messages.append(LooseMessage(offset, RECORD_PREFIX + length,
                                                         channel_id, log_time))
                counts[channel_id] += 1
                note_time(log_time)
        elif opcode == Opcode.ATTACHMENT:
            try:
                index.attachments.append(_read_attachment_info(stream, offset, length))
            except (McapError, struct.error, UnicodeDecodeError) as err:
                index.problems.append(f"attachment at byte {offset} does not parse: {err}")
        offset += RECORD_PREFIX + length
        if opcode == Opcode.FOOTER:
            stream.seek(offset)
            index.complete = stream.read(len(MAGIC)) == MAGIC
            if not index.complete:
                index.truncated_at = offset
            break
    index.message_counts = dict(sorted(counts.items()))
    index.start_ns = start or 0
    index.end_ns = end or 0
    return index
