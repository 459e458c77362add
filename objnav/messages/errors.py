"""Errors of the message layer."""

from objnav.errors import ObjnavError


class MessageError(ObjnavError):
    """A message that cannot be built, encoded or decoded."""


class UnknownMessageType(MessageError):
    """A message type that no typestore in use defines."""
