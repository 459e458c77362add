"""The log writer: one run, one ros2-profile MCAP file.

A thin layer over ``mcap.writer.Writer``: it registers ros2msg schemas from objnav's
typestore, serialises messages to CDR, enforces the topic contract, and closes a chunk at
least every ``flush_interval_s`` of log time so that a killed recorder loses little (and, for
live recorders only, of wall time as well).
"""

from __future__ import annotations

import os
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Self

from mcap.writer import Writer

from objnav import __version__ as objnav_version
from objnav import outputs
from objnav.messages import msgdef, msgtype_of, spec_for
from objnav.messages.errors import MessageError
from objnav.messages.typestore import typestore
from objnav.outputs import PathLike
from recorders.errors import RecorderError
from recorders.logwriter.metadata import RUN_METADATA, Attachment, RunMetadata
from recorders.logwriter.options import WriterOptions
from recorders.logwriter.qos import channel_metadata

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
NS_PER_S = 1_000_000_000


class WriterError(RecorderError):
    """A message or record the writer refuses."""


class LogExistsError(RecorderError):
    """The output file exists and overwriting was not asked for."""


def library_identifier() -> str:
    from mcap.writer import LIBRARY_IDENTIFIER

    return f"objnav/{objnav_version}; {LIBRARY_IDENTIFIER}"


def check_log_output(path: Path, *, overwrite: bool, inputs: Iterable[PathLike | None] = ()) -> None:
    """The one output rule (``objnav.outputs``) with the recorder's errors."""
    try:
        outputs.check_output(path, overwrite=overwrite, inputs=inputs)
    except outputs.OutputExistsError as err:
        raise LogExistsError(str(err)) from None
    except outputs.OutputError as err:
        raise RecorderError(str(err)) from None


class LogWriter:
    """Writes one objnav log. Use as a context manager, or call ``close()``.

    The log is written to a unique temporary file beside ``path`` (``temporary``) and renamed
    to ``path`` by ``close()``, when it is whole. Leaving the ``with`` block on an error removes
    it, unless ``keep_on_error`` (a live recorder: what was recorded cannot be recorded again)
    closes it as a complete, indexed log of what was written. A killed process leaves the
    temporary file, which ``objnav log recover`` reads.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        options: WriterOptions | None = None,
        *,
        overwrite: bool = False,
        enforce_contract: bool = True,
        inputs: Iterable[PathLike | None] = (),
        keep_on_error: bool = False,
    ) -> None:
        self.path = Path(path)
        self.options = options or WriterOptions()
        self._enforce_contract = enforce_contract
        self._overwrite = overwrite
        self._keep_on_error = keep_on_error
        check_log_output(self.path, overwrite=overwrite, inputs=inputs)
        try:
            self.temporary = outputs.temporary_beside(self.path)
        except outputs.OutputError as err:
            raise RecorderError(str(err)) from None
        self._stream = open(self.temporary, "wb", buffering=1024 * 1024)  # noqa: SIM115
        self._writer = Writer(
            self._stream,
            chunk_size=self.options.chunk_size,
            compression=self.options.compression.mcap_type,
        )
        self._writer.start(profile=PROFILE, library=library_identifier())
        self._store = typestore()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, tuple[int, str]] = {}
        self._flush_interval_ns = int(self.options.flush_interval_s * NS_PER_S)
        self._chunk_first_log_time: int | None = None
        self._last_flush_wall = self._wall_clock()
        self._sequence: dict[str, int] = {}
        self._message_count = 0
        self._closed = False

    # --- channels -----------------------------------------------------------------------------

    def add_topic(self, topic: str, msgtype: str) -> int:
        """Declare ``topic`` with ``msgtype``; returns its channel id. Writing declares too."""
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != msgtype:
                raise WriterError(f"{self.path}: topic {topic} already carries {known[1]}, "
                                  f"not {msgtype}")
            return known[0]
        if self._enforce_contract:
            spec = spec_for(topic)
            if spec is not None and spec.msgtype != msgtype:
                raise WriterError(f"{self.path}: topic {topic} carries {spec.msgtype} in the "
                                  f"objnav contract, not {msgtype}")
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            try:
                text = msgdef(msgtype)
            except MessageError as err:
                raise WriterError(f"{self.path}: topic {topic}: {err}") from None
            schema_id = self._writer.register_schema(msgtype, SCHEMA_ENCODING, text.encode())
            self._schemas[msgtype] = schema_id
        return self._register_channel(topic, msgtype, schema_id)

    def _register_channel(self, topic: str, msgtype: str, schema_id: int) -> int:
        """The channel of ``topic``, its metadata the offered QoS as rosbag2 records it."""
        channel_id = self._writer.register_channel(topic, MESSAGE_ENCODING, schema_id,
                                                   channel_metadata(topic))
        self._channels[topic] = (channel_id, msgtype)
        return channel_id

    # --- messages -----------------------------------------------------------------------------

    def write(self, topic: str, message: object, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Serialise ``message`` to CDR and write it on ``topic`` at ``log_time_ns``."""
        msgtype = msgtype_of(message)
        channel_id = self.add_topic(topic, msgtype)
        try:
            data = self._store.serialize_cdr(message, msgtype)
        except Exception as err:  # rosbags raises several types for malformed messages
            raise WriterError(f"{self.path}: cannot serialise {msgtype} on {topic}: {err}") from None
        self._add(topic, channel_id, data, log_time_ns, publish_time_ns)

    def write_serialized(self, topic: str, msgtype: str, data: bytes | memoryview,
                         log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Write already CDR-encoded ``data`` of ``msgtype`` on ``topic``."""
        channel_id = self.add_topic(topic, msgtype)
        self._add(topic, channel_id, data, log_time_ns, publish_time_ns)

    def _add(self, topic: str, channel_id: int, data: bytes | memoryview, log_time_ns: int,
             publish_time_ns: int | None) -> None:
        if self._closed:
            raise WriterError(f"{self.path}: write after close")
        if log_time_ns < 0:
            raise WriterError(f"{self.path}: negative log time {log_time_ns} on {topic}")
        sequence = self._sequence.get(topic, 0)
        self._sequence[topic] = sequence + 1
        self._writer.add_message(
            channel_id=channel_id,
            log_time=log_time_ns,
            data=data,  # type: ignore[arg-type]  # the record builder takes any buffer
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            sequence=sequence,
        )
        self._message_count += 1
        first = self._chunk_first_log_time
        if first is None:
            self._chunk_first_log_time = log_time_ns
        elif log_time_ns - first >= self._flush_interval_ns or (
                self.options.wall_clock_flush
                and time.monotonic() - self._last_flush_wall >= self.options.flush_interval_s):
            self.flush()

    def _wall_clock(self) -> float:
        # Only a live recorder reads the clock: a deterministic writer never depends on it.
        return time.monotonic() if self.options.wall_clock_flush else 0.0

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the OS."""
        self._writer.flush()
        if self.options.fsync_on_flush:
            os.fsync(self._stream.fileno())
        self._chunk_first_log_time = None
        self._last_flush_wall = self._wall_clock()

    # --- attachments and metadata -------------------------------------------------------------

    def attach(self, attachment: Attachment) -> None:
        self._writer.add_attachment(
            create_time=attachment.create_time_ns,
            log_time=attachment.log_time_ns,
            name=attachment.name,
            media_type=attachment.media_type,
            data=attachment.data,
        )

    def add_metadata(self, name: str, record: dict[str, str]) -> None:
        bad = [k for k, v in record.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise WriterError(f"{self.path}: metadata {name}: values must be strings ({bad[0]!r})")
        self._writer.add_metadata(name, dict(sorted(record.items())))

    def add_run_metadata(self, run: RunMetadata, versions: dict[str, str] | None = None) -> None:
        self.add_metadata(RUN_METADATA, run.to_record(versions))

    # --- life cycle ---------------------------------------------------------------------------

    @property
    def message_count(self) -> int:
        return self._message_count

    def close(self) -> None:
        """Write the summary (indexes, statistics), close the file and rename it into place."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
            self._stream.flush()
            if self.options.fsync_on_close:
                os.fsync(self._stream.fileno())
            self._stream.close()
            outputs.commit(self.temporary, self.path, overwrite=self._overwrite)
        except outputs.OutputExistsError as err:
            raise LogExistsError(str(err)) from None
        except BaseException:
            self._stream.close()
            self.temporary.unlink(missing_ok=True)
            raise

    def abort(self) -> None:
        """Close without writing the log: nothing is left at ``path`` or beside it."""
        if self._closed:
            return
        self._closed = True
        self._stream.close()
        self.temporary.unlink(missing_ok=True)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc is None or self._keep_on_error:
            self.close()
        else:
            self.abort()

    def __repr__(self) -> str:
        return f"LogWriter({str(self.path)!r}, {self._message_count} messages)"



@dataclass(frozen=True)
class ForeignSchema:
    """The schema record of a type objnav does not know."""

    name: str
    encoding: str
    data: bytes


class ForeignTypesWriter(LogWriter, ABC):
    """The log writer that also declares topics of types objnav does not know (kept by an
    import, copied from a source log) with a schema each subclass supplies; a contract topic
    still carries only its contract type."""

    @abstractmethod
    def is_foreign(self, msgtype: str) -> bool:
        """Whether ``msgtype`` is declared with :meth:`foreign_schema`, not objnav's."""

    @abstractmethod
    def foreign_schema(self, topic: str, msgtype: str) -> ForeignSchema:
        """The schema record ``topic``'s foreign ``msgtype`` is declared with."""

    def add_topic(self, topic: str, msgtype: str) -> int:
        if topic in self._channels or not self.is_foreign(msgtype):
            return super().add_topic(topic, msgtype)
        spec = spec_for(topic)
        if spec is not None:
            raise WriterError(f"{self.path}: topic {topic} carries {spec.msgtype} in the objnav "
                              f"contract, not {msgtype}")
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            schema = self.foreign_schema(topic, msgtype)
            schema_id = self._writer.register_schema(schema.name, schema.encoding, schema.data)
            self._schemas[msgtype] = schema_id
        return self._register_channel(topic, msgtype, schema_id)
