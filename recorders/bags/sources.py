"""Opening ROS bags of every kind rosbags reads, and reading several of them as one stream.

Accepted: ROS 1 ``.bag`` files (v2.0, indexed), ROS 2 bag directories (``metadata.yaml`` with
sqlite3 or mcap storage) and bare ROS 2 storage files (``.mcap``, ``.db3``). What a file is, is
told from its first bytes, so a misnamed or foreign file gets an error that says what it is.
Errors name the file; errors while reading (a damaged chunk) do too.
"""

from __future__ import annotations

import contextlib
import heapq
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from rosbags import rosbag1, rosbag2
from rosbags.interfaces import Connection, MessageDefinitionFormat

from recorders.bags.errors import BagReadError
from recorders.bags.names import topic_key

ROS1_MAGIC = b"#ROSBAG V"
MCAP_MAGIC = b"\x89MCAP"
SQLITE_MAGIC = b"SQLite format 3\x00"


class BagKind(StrEnum):
    ROS1 = "ROS 1 bag"
    ROS2_DIRECTORY = "ROS 2 bag directory"
    ROS2_MCAP = "ROS 2 MCAP file"
    ROS2_SQLITE = "ROS 2 sqlite3 file"

    @property
    def is_ros1(self) -> bool:
        return self is BagKind.ROS1


def bag_kind(path: Path) -> BagKind:
    """What ``path`` is, from its content; an error naming the file when it is no bag."""
    if not path.exists():
        raise BagReadError(f"{path}: no such file or directory")
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise BagReadError(f"{path}: a directory without metadata.yaml, so not a ROS 2 bag")
        return BagKind.ROS2_DIRECTORY
    try:
        with open(path, "rb") as stream:
            head = stream.read(16)
    except OSError as err:
        raise BagReadError(f"{path}: cannot read: {err.strerror}") from None
    if not head:
        raise BagReadError(f"{path}: empty file, not a bag")
    if head.startswith(ROS1_MAGIC):
        return BagKind.ROS1
    if head.startswith(MCAP_MAGIC):
        if path.suffix != ".mcap":
            raise BagReadError(f"{path}: an MCAP file; name it *.mcap to import it")
        return BagKind.ROS2_MCAP
    if head.startswith(SQLITE_MAGIC):
        if path.suffix != ".db3":
            raise BagReadError(f"{path}: an sqlite3 file; name it *.db3 to import it as a ROS 2 bag")
        return BagKind.ROS2_SQLITE
    raise BagReadError(f"{path}: not a ROS bag (neither a ROS 1 .bag, a ROS 2 bag directory, "
                       "nor a ROS 2 .mcap or .db3 file)")


@dataclass(frozen=True)
class SourceConnection:
    """One connection (topic + type, per publisher in ROS 1) of one bag."""

    bag: Path
    kind: BagKind
    topic: str  # as the bag spells it
    msgtype: str  # pkg/msg/Name
    definition_format: MessageDefinitionFormat
    definition: str  # empty when the bag carries none
    count: int
    handle: Connection  # rosbags' own, to ask its reader for messages

    @property
    def key(self) -> str:
        return topic_key(self.topic)

    @property
    def has_definition(self) -> bool:
        return self.definition_format is not MessageDefinitionFormat.NONE and bool(
            self.definition.strip())


class OpenBag:
    """One open bag: its connections and its messages in receive-time order."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.kind = bag_kind(path)
        reader: Any
        try:
            reader = rosbag1.Reader(path) if self.kind.is_ros1 else rosbag2.Reader(path)
            reader.open()
        except (rosbag1.ReaderError, rosbag2.ReaderError) as err:
            raise BagReadError(f"{path}: cannot read the {self.kind}: {_reason(err)}") from None
        except Exception as err:  # rosbags' storage readers raise more than ReaderError
            raise BagReadError(f"{path}: cannot read the {self.kind}: "
                               f"{type(err).__name__}: {_reason(err)}") from None
        self._reader = reader
        self.connections: tuple[SourceConnection, ...] = tuple(
            SourceConnection(path, self.kind, c.topic, c.msgtype, c.msgdef.format, c.msgdef.data,
                             int(c.msgcount), c)
            for c in reader.connections
        )

    @property
    def message_count(self) -> int:
        return sum(c.count for c in self.connections)

    def messages(self, connections: Sequence[SourceConnection]) -> Iterator[
            tuple[SourceConnection, int, bytes]]:
        """(connection, receive time ns, raw data) in time order, for ``connections`` of this bag."""
        if not connections:
            return
        by_handle = {id(c.handle): c for c in connections}
        by_id = {(c.handle.topic, c.handle.id): c for c in connections}
        try:
            for handle, timestamp, data in self._reader.messages(
                    connections=[c.handle for c in connections]):
                connection = by_handle.get(id(handle)) or by_id[(handle.topic, handle.id)]
                yield connection, int(timestamp), data
        except (rosbag1.ReaderError, rosbag2.ReaderError) as err:
            raise BagReadError(f"{self.path}: damaged {self.kind}: {_reason(err)}") from None
        except KeyError as err:
            raise BagReadError(f"{self.path}: damaged {self.kind}: a message on an unknown "
                               f"connection {err}") from None
        except Exception as err:  # decompressors and sqlite raise their own errors
            raise BagReadError(f"{self.path}: damaged {self.kind}: "
                               f"{type(err).__name__}: {_reason(err)}") from None

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._reader.close()


def _reason(err: BaseException) -> str:
    text = " ".join(str(a) for a in err.args) if err.args else type(err).__name__
    return text.strip().rstrip(".") or type(err).__name__


@contextlib.contextmanager
def open_bags(paths: Iterable[Path]) -> Iterator[list[OpenBag]]:
    """Every bag of ``paths`` open (the same path twice is an error), closed on exit."""
    bags: list[OpenBag] = []
    seen: set[Path] = set()
    try:
        for path in paths:
            resolved = path.resolve()
            if resolved in seen:
                raise BagReadError(f"{path}: given twice")
            seen.add(resolved)
            bags.append(OpenBag(path))
        yield bags
    finally:
        for bag in bags:
            bag.close()


def merged_messages(bags: Sequence[OpenBag], connections: Sequence[SourceConnection]) -> Iterator[
        tuple[SourceConnection, int, bytes]]:
    """The messages of ``connections`` from all ``bags`` in receive-time order; ties keep the
    order the bags were given in."""
    streams = []
    for order, bag in enumerate(bags):
        own = [c for c in connections if c.bag == bag.path]
        streams.append(((t, order, i, conn, data) for i, (conn, t, data) in
                        enumerate(bag.messages(own))))
    for t, _order, _i, connection, data in heapq.merge(*streams, key=lambda e: (e[0], e[1], e[2])):
        yield connection, t, data
