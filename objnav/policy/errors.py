"""Errors of the policy package."""

from objnav.errors import ObjnavError


class PolicyError(ObjnavError):
    """A strategy that cannot be built as asked (what it needs is missing)."""
