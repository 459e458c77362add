"""Errors of the recorders package."""

from objnav.errors import ObjnavError


class RecorderError(ObjnavError):
    """A recording that cannot be made as asked."""
