"""Errors of the SLAM package."""

from objnav.errors import ObjnavError


class SlamError(ObjnavError):
    """Visual odometry asked to work on input it cannot use."""
