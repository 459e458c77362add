"""The objnav log writer: ros2-profile MCAP with CDR messages, attachments and run metadata."""

from recorders.mcap.metadata import RUN_METADATA, Attachment, AttachmentKind, RunMetadata
from recorders.mcap.options import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_COMPRESSION,
    DEFAULT_FLUSH_INTERVAL_S,
    Compression,
    WriterOptions,
)
from recorders.mcap.writer import LogExistsError, LogWriter, WriterError

__all__ = [
    "DEFAULT_CHUNK_SIZE",
    "DEFAULT_COMPRESSION",
    "DEFAULT_FLUSH_INTERVAL_S",
    "RUN_METADATA",
    "Attachment",
    "AttachmentKind",
    "Compression",
    "LogExistsError",
    "LogWriter",
    "RunMetadata",
    "WriterError",
    "WriterOptions",
]
