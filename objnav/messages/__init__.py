"""The log contract every part of objnav shares: topics, message types, conversions."""

from objnav.messages.errors import MessageError, UnknownMessageType
from objnav.messages.topics import TOPICS, Role, Topic, TopicSpec, spec_for, topics_with_role
from objnav.messages.typestore import (
    deserialize,
    message_class,
    msgdef,
    msgtype_of,
    new_typestore,
    serialize,
    typestore,
)

__all__ = [
    "TOPICS",
    "MessageError",
    "Role",
    "Topic",
    "TopicSpec",
    "UnknownMessageType",
    "deserialize",
    "message_class",
    "msgdef",
    "msgtype_of",
    "new_typestore",
    "serialize",
    "spec_for",
    "topics_with_role",
    "typestore",
]
