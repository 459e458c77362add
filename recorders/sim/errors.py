"""Errors of the simulator."""

from recorders.errors import RecorderError


class SceneError(RecorderError):
    """A scene file that does not describe a valid apartment (file and line in the message)."""


class SimError(RecorderError):
    """A simulation that cannot run as configured."""
