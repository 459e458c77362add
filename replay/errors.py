"""Errors of the replay package; each message names the log and the problem."""

from objnav.errors import ObjnavError


class ReplayError(ObjnavError):
    """A log that cannot be read, checked or replayed as asked."""


class LogNotFoundError(ReplayError):
    """The log file does not exist."""


class NotAnMcapError(ReplayError):
    """The file is empty or not MCAP at all."""


class UnsupportedLogError(ReplayError):
    """MCAP of another profile or encoding than ros2 / ros2msg / cdr."""


class DamagedLogError(ReplayError):
    """The log is damaged beyond what tolerant reading can work around."""


class DecodeError(ReplayError):
    """A message that does not decode with its schema."""
