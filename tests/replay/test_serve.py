"""`objnav serve LOG`: a log over the Foxglove WebSocket protocol, with its own topics, schemas
and CDR bytes, received by a WebSocket client."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from objnav.cli.main import main
from recorders.live import LiveServer
from replay.reader import LogReader
from replay.serve import advertise, play
from tests.recorders.foxglove_client import (
    SUBPROTOCOLS,
    advertised,
    connect,
    free_port,
    log_channels,
    log_messages,
)


def test_a_client_gets_the_logs_channels_and_every_message(synthetic_log: Path) -> None:
    expected = log_messages(synthetic_log)
    with LogReader(synthetic_log) as reader, LiveServer(port=0) as server:
        topics = advertise(reader, server)
        client = connect(server.port)
        try:
            assert client.headers["sec-websocket-protocol"] in SUBPROTOCOLS
            client.poll_until(lambda r: r.server_info is not None and len(r.channels) == topics)
            assert client.received.server_info is not None
            assert "time" in client.received.server_info["capabilities"]
            assert advertised(client.received) == log_channels(synthetic_log)
            client.subscribe(list(client.received.channels))
            deadline = time.monotonic() + 10
            while server.subscriptions < topics and time.monotonic() < deadline:
                time.sleep(0.01)
            assert server.subscriptions == topics
            sent: list[int] = []
            player = threading.Thread(target=lambda: sent.append(play(reader, server, speed=20)))
            started = time.monotonic()
            player.start()
            # The last time update may come after the last message.
            client.poll_until(lambda r: len(r.messages) == len(expected)
                              and bool(r.times) and r.times[-1] == expected[-1][1])
            player.join()
            elapsed = time.monotonic() - started
        finally:
            client.close()
    assert sent == [len(expected)]
    assert client.received.messages == expected  # in log-time order, bytes as logged
    span_s = (expected[-1][1] - expected[0][1]) / 1e9
    assert elapsed >= span_s / 20 * 0.9  # paced at 20x
    assert client.received.times == sorted(client.received.times)
    assert client.received.times[-1] == expected[-1][1]


def test_objnav_serve_waits_for_a_client_then_plays_the_log(
        synthetic_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    port = free_port()
    codes: list[int] = []
    command = threading.Thread(target=lambda: codes.append(
        main(["serve", str(synthetic_log), "--port", str(port), "--speed", "50"])))
    command.start()
    client = connect(port)
    try:
        channels = log_channels(synthetic_log)
        client.poll_until(lambda r: len(r.channels) == len(channels))
        assert advertised(client.received) == channels
        client.subscribe(list(client.received.channels))
        command.join(timeout=30)
        assert not command.is_alive()
        with pytest.raises(ConnectionError):  # the server stops when the log has played
            client.poll_until(lambda r: False)
    finally:
        client.close()
    assert codes == [0]
    expected = log_messages(synthetic_log)
    received = client.received.messages
    # Playback starts at the first subscription: some of the first messages may precede the rest.
    assert len(received) > len(expected) // 2
    assert set(received) <= set(expected)
    out, err = capsys.readouterr()
    assert f"serving on ws://127.0.0.1:{port}; waiting for Foxglove to connect" in err
    assert out == f"{synthetic_log}: served {len(expected)} messages on {len(channels)} topics\n"


def test_a_port_in_use_is_a_one_line_error(synthetic_log: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    with LiveServer(port=0) as server:
        port = server.port
        assert main(["serve", str(synthetic_log), "--port", str(port)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"objnav: error: 127.0.0.1:{port}: cannot serve")
    assert "in use" in err
    assert len(err.strip().splitlines()) == 1
