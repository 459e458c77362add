"""Errors of trajectory evaluation; each message names the file (or log topic) and the problem."""

from objnav.errors import ObjnavError


class EvaluationError(ObjnavError):
    """A trajectory that cannot be read, associated, aligned or evaluated as asked."""
