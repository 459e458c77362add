"""Errors of the simulator."""

from objnav.world.errors import EpisodeError
from recorders.errors import RecorderError


class SimError(RecorderError, EpisodeError):
    """A simulation that cannot run as configured (an episode error, raised by the simulator)."""
