"""``objnav export rosbag2``: an objnav log as a ROS 2 bag directory (``metadata.yaml`` plus one
mcap or sqlite3 storage file), written with rosbags' rosbag2 Writer.

Every topic keeps its type and the definition the log carries (objnav_msgs and vision_msgs
included), its type hash (RIHS01) and an offered QoS profile, so ``ros2 bag info`` and
``ros2 bag play`` have what they read. The log's metadata records travel as the bag's
``custom_data``; attachments have no place in a ROS 2 bag and are listed as left out. Messages
are copied as CDR bytes with their log times. The directory appears only when complete.

Reading the log is the caller's business (``replay``), so this module only takes topics and
(topic, time, bytes) triples.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Final, Literal

from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from objnav.messages.typestore import typestore as objnav_typestore
from recorders.bags.errors import ExportError
from recorders.bags.output import check_output, partial_path, replace_directory
from recorders.bags.types import types_from_definition
from recorders.logwriter.qos import offered_qos

# rosbag2 metadata version 8 is the newest whose QoS block ROS 2 Humble still parses; Jazzy
# reads it as well.
ROSBAG2_VERSION: Final[Literal[8]] = 8
SERIALIZATION_FORMAT = "cdr"


class Storage(StrEnum):
    MCAP = "mcap"
    SQLITE3 = "sqlite3"

    @property
    def plugin(self) -> StoragePlugin:
        return StoragePlugin.MCAP if self is Storage.MCAP else StoragePlugin.SQLITE3


@dataclass(frozen=True)
class ExportTopic:
    topic: str
    msgtype: str
    schema_encoding: str  # ros2msg or ros2idl; empty when the log has no definition
    definition: str


@dataclass(frozen=True)
class ExportedTopic:
    topic: str
    msgtype: str
    count: int
    durability: str


@dataclass(frozen=True)
class ExportResult:
    directory: Path
    storage: Storage
    topics: tuple[ExportedTopic, ...]
    start_ns: int
    end_ns: int
    left_out: tuple[str, ...]

    @property
    def messages(self) -> int:
        return sum(t.count for t in self.topics)


def _definition(topic: ExportTopic, source: str) -> tuple[str, str]:
    """The definition text and RIHS01 hash of the topic's type."""
    if not topic.definition.strip():
        store = objnav_typestore()
        if topic.msgtype not in store.fielddefs:
            raise ExportError(f"{source}: topic {topic.topic}: the log has no definition of "
                              f"{topic.msgtype} and objnav does not know it")
        text, _ = store.generate_msgdef(topic.msgtype, ros_version=2)
        return text, store.hash_rihs01(topic.msgtype)
    fmt = (MessageDefinitionFormat.IDL if topic.schema_encoding == "ros2idl"
           else MessageDefinitionFormat.MSG)
    try:
        store = get_typestore(Stores.EMPTY)
        store.register(types_from_definition(fmt, topic.definition, topic.msgtype))
        return topic.definition, store.hash_rihs01(topic.msgtype)
    except Exception as err:  # rosbags' parsers raise several kinds of errors
        raise ExportError(f"{source}: topic {topic.topic}: the definition of {topic.msgtype} does not "
                          f"parse: {err}") from None


def export_rosbag2(topics: Sequence[ExportTopic], messages: Iterable[tuple[str, int, bytes]],
                   directory: Path, *, source: str, storage: Storage = Storage.MCAP,
                   overwrite: bool = False,
                   custom_data: dict[str, str] | None = None,
                   left_out: Sequence[str] = ()) -> ExportResult:
    """Write ``messages`` (topic, log time ns, CDR bytes) of ``topics`` as the bag ``directory``;
    ``source`` names the log in errors."""
    check_output(directory, overwrite=overwrite, directory=True)
    staging = partial_path(directory)
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    bag = staging / directory.name
    try:
        writer = Writer(bag, version=ROSBAG2_VERSION, storage_plugin=storage.plugin)
        if storage is Storage.MCAP:
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in sorted((custom_data or {}).items()):
            writer.set_custom_data(key, value)
        writer.open()
        try:
            connections = {}
            for topic in topics:
                text, rihs01 = _definition(topic, source)
                qos = offered_qos(topic.topic)
                connections[topic.topic] = writer.add_connection(
                    topic.topic, topic.msgtype, msgdef=text, rihs01=rihs01,
                    serialization_format=SERIALIZATION_FORMAT, offered_qos_profiles=[qos])
            counts = dict.fromkeys(connections, 0)
            start, end = 2**63 - 1, 0
            for topic_name, t, data in messages:
                connection = connections.get(topic_name)
                if connection is None:
                    raise ExportError(f"{source}: a message on {topic_name}, which is not a listed "
                                      "topic")
                writer.write(connection, t, data)
                counts[topic_name] += 1
                start, end = min(start, t), max(end, t)
        except BaseException:
            writer.abort()
            raise
        writer.close()
        replace_directory(bag, directory)
    finally:
        with contextlib.suppress(OSError):
            shutil.rmtree(staging)
    exported = tuple(ExportedTopic(t.topic, t.msgtype, counts[t.topic],
                                   offered_qos(t.topic).durability.name.lower()) for t in topics)
    return ExportResult(directory, storage, exported, start if end else 0, end, tuple(left_out))
