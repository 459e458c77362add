"""The live view: a Foxglove WebSocket server (foxglove-sdk, the ``live`` extra) that carries a
log's topics as they are: the same topic names, schemas (ros2msg) and CDR bytes, stamped with
log time, the server's clock following it. ``LiveLogWriter`` tees a recording into one.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Self, cast

from objnav.messages import msgdef
from recorders.errors import RecorderError
from recorders.logwriter.options import WriterOptions
from recorders.logwriter.qos import channel_metadata
from recorders.logwriter.writer import MESSAGE_ENCODING, SCHEMA_ENCODING, LogWriter

if TYPE_CHECKING:
    from foxglove.websocket import ServerListener

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
SERVER_NAME = "objnav"


class LiveError(RecorderError):
    """The live server cannot start or carry a topic."""


@dataclass(frozen=True)
class LiveSchema:
    name: str
    encoding: str
    data: bytes


class _Subscriptions:
    """The server's listener: counts subscriptions and signals the first one."""

    def __init__(self) -> None:
        self.first = threading.Event()
        self._lock = threading.Lock()
        self.count = 0

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self.count += 1
        self.first.set()

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self.count -= 1


class LiveServer:
    """A Foxglove WebSocket server on ``host:port`` (port 0: any free port). Use as a context
    manager, or call ``close()``."""

    def __init__(self, port: int = DEFAULT_PORT, host: str = DEFAULT_HOST) -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._foxglove = foxglove
        self._context = foxglove.Context()
        self._subscriptions = _Subscriptions()
        try:
            self._server = foxglove.start_server(
                name=SERVER_NAME, host=host, port=port, capabilities=[Capability.Time],
                # The SDK calls the callbacks a listener has; the Protocol lists them all.
                server_listener=cast("ServerListener", self._subscriptions),
                context=self._context)
        except Exception as err:  # the SDK reports bind failures as a RuntimeError of its own
            raise LiveError(f"{host}:{port}: cannot serve: {err}") from None
        self.host = host
        self._channels: dict[str, Any] = {}

    @property
    def port(self) -> int:
        return int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def add_channel(self, topic: str, message_encoding: str, schema: LiveSchema | None,
                    metadata: dict[str, str]) -> None:
        """Advertise ``topic``; a topic already advertised keeps its channel."""
        if topic in self._channels:
            return
        sdk_schema = None if schema is None else self._foxglove.Schema(
            name=schema.name, encoding=schema.encoding, data=schema.data)
        try:
            self._channels[topic] = self._foxglove.Channel(
                topic, schema=sdk_schema, message_encoding=message_encoding,
                context=self._context, metadata=dict(metadata))
        except Exception as err:  # the SDK refuses some topic and schema combinations
            raise LiveError(f"{self.url}: cannot advertise {topic}: {err}") from None

    def log(self, topic: str, data: bytes | memoryview, log_time_ns: int) -> None:
        """Send ``data`` (encoded as the channel says) on an advertised ``topic``."""
        self._channels[topic].log(bytes(data), log_time=log_time_ns)

    def broadcast_time(self, log_time_ns: int) -> None:
        self._server.broadcast_time(log_time_ns)

    def new_session(self) -> None:
        """Tell clients to drop what they have (playback starts over)."""
        self._server.clear_session()

    def wait_for_subscriber(self, timeout_s: float | None = None) -> bool:
        """Block until a client subscribes to a channel (or ``timeout_s`` passes)."""
        return self._subscriptions.first.wait(timeout_s)

    @property
    def subscriptions(self) -> int:
        return self._subscriptions.count

    def close(self) -> None:
        self._server.stop()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class LiveLogWriter(LogWriter):
    """The log writer, teeing every channel and message to a live server as it is written: the
    log is the same as without it."""

    def __init__(self, path: str | Path, server: LiveServer, options: WriterOptions | None = None,
                 *, overwrite: bool = False, inputs: Iterable[Path] = ()) -> None:
        super().__init__(path, options, overwrite=overwrite, inputs=inputs)
        self._live = server

    def _register_channel(self, topic: str, msgtype: str, schema_id: int) -> int:
        channel_id = super()._register_channel(topic, msgtype, schema_id)
        schema = LiveSchema(msgtype, SCHEMA_ENCODING, msgdef(msgtype).encode())
        self._live.add_channel(topic, MESSAGE_ENCODING, schema, channel_metadata(topic))
        return channel_id

    def _add(self, topic: str, channel_id: int, data: bytes | memoryview, log_time_ns: int,
             publish_time_ns: int | None) -> None:
        super()._add(topic, channel_id, data, log_time_ns, publish_time_ns)
        self._live.broadcast_time(log_time_ns)
        self._live.log(topic, data, log_time_ns)
