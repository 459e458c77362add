"""Errors of the semantic package."""

from objnav.errors import ObjnavError


class SemanticError(ObjnavError):
    """A corpus, annotation file or model that cannot be used as asked."""
