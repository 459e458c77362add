"""Errors of the world model."""

from objnav.errors import ObjnavError


class WorldError(ObjnavError):
    """A world (scene or episode) that cannot be described as given."""


class SceneError(WorldError):
    """A scene file that does not describe a valid apartment (file and line in the message)."""


class EpisodeError(WorldError):
    """An episode that cannot run as configured (its configuration, target or model)."""
