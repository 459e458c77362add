"""Getting runs out of logs: the typed, time-ordered, seekable log reader and its tools."""

from replay.errors import (
    DamagedLogError,
    DecodeError,
    LogNotFoundError,
    NotAnMcapError,
    ReplayError,
    UnsupportedLogError,
)
from replay.reader import LogMessage, LogReader, LogSummary, TopicInfo

__all__ = [
    "DamagedLogError",
    "DecodeError",
    "LogMessage",
    "LogNotFoundError",
    "LogReader",
    "LogSummary",
    "NotAnMcapError",
    "ReplayError",
    "TopicInfo",
    "UnsupportedLogError",
]
