"""Errors of the mapping package."""

from objnav.errors import ObjnavError


class MappingError(ObjnavError):
    """A map that cannot be built, read or written as asked."""
