"""The objnav log writer: ros2-profile MCAP with CDR messages, attachments and run metadata."""

from recorders.logwriter.metadata import RUN_METADATA, Attachment, AttachmentKind, RunMetadata
from recorders.logwriter.options import (
    DEFAULT_CHUNK_SIZE,
    DEFAULT_COMPRESSION,
    DEFAULT_FLUSH_INTERVAL_S,
    Compression,
    WriterOptions,
)
from recorders.logwriter.writer import LogExistsError, LogWriter, WriterError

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
