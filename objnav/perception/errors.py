"""Errors of the perception package."""

from objnav.errors import ObjnavError


class PerceptionError(ObjnavError):
    """A detector that cannot be built or cannot run on the frame it was given."""
