"""The live tee: a recording served to Foxglove as it is written, the log unchanged by it; and
`objnav record sim --live`."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from objnav.cli.main import main
from recorders.live import LiveLogWriter, LiveServer
from recorders.logwriter import LogWriter, WriterOptions
from replay.reader import LogReader
from tests.recorders.foxglove_client import (
    FoxgloveClient,
    advertised,
    connect,
    free_port,
    log_channels,
    log_messages,
)

# No chunk is closed on the wall clock, so that the two logs compared are written alike.
OPTIONS = WriterOptions(chunk_size=64 * 1024, flush_interval_s=3600.0)


def test_the_tee_serves_what_it_writes_and_writes_the_same_log(synthetic_log: Path,
                                                               tmp_path: Path) -> None:
    with LogReader(synthetic_log) as reader:
        source = [(m.topic, m.msgtype, m.log_time_ns, m.data) for m in reader.raw_messages()]
    first_of_topic = {}
    for i, (topic, *_) in enumerate(source):
        first_of_topic.setdefault(topic, i)
    plain, teed = tmp_path / "plain.mcap", tmp_path / "teed.mcap"
    with LogWriter(plain, OPTIONS) as writer:
        for topic, msgtype, t, data in source:
            writer.write_serialized(topic, msgtype, data, t)
    with LiveServer(port=0) as server, LiveLogWriter(teed, server, OPTIONS) as writer:
        client = connect(server.port)
        try:
            client.poll_until(lambda r: r.server_info is not None)
            for i in sorted(first_of_topic.values()):  # every channel, then subscriptions
                writer.write_serialized(source[i][0], source[i][1], source[i][3], source[i][2])
            client.poll_until(lambda r: len(r.channels) == len(first_of_topic))
            client.subscribe(list(client.received.channels))
            deadline = time.monotonic() + 10
            while server.subscriptions < len(first_of_topic) and time.monotonic() < deadline:
                time.sleep(0.01)
            rest = [m for i, m in enumerate(source) if i not in set(first_of_topic.values())]
            for topic, msgtype, t, data in rest:
                writer.write_serialized(topic, msgtype, data, t)
            client.poll_until(lambda r: len(r.messages) == len(rest))
        finally:
            client.close()
    assert client.received.messages == [(topic, t, data) for topic, _, t, data in rest]
    assert advertised(client.received) == log_channels(teed)
    assert {c["topic"]: c["metadata"] for c in client.received.channels.values()} == {
        topic: dict(c.metadata) for topic, c in _channels(teed).items()}
    assert teed.read_bytes() == plain.read_bytes()


def _channels(log: Path) -> dict[str, object]:
    with LogReader(log) as reader:
        return {c.topic: c for c in reader.index.channels.values()}


def test_record_sim_live_serves_the_episode_as_it_runs(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    port = free_port()
    log = tmp_path / "live.mcap"
    codes: list[int] = []
    command = threading.Thread(target=lambda: codes.append(main([
        "record", "sim", "-o", str(log), "--live", "--port", str(port), "--max-time", "6",
        "--width", "64", "--height", "48"])))
    command.start()
    client: FoxgloveClient | None = None
    try:
        client = connect(port)
        subscribed: set[int] = set()
        while True:  # subscribe to each channel as it is advertised, until the episode ends
            try:
                client.poll()
            except ConnectionError:
                break
            new = set(client.received.channels) - subscribed
            if new:
                client.subscribe(sorted(new))
                subscribed |= new
    finally:
        if client is not None:
            client.close()
        command.join(timeout=120)
    assert codes == [0]
    assert f"{log}: serving the episode on ws://127.0.0.1:{port}" in capsys.readouterr().err
    assert advertised(client.received) == log_channels(log)
    received = client.received.messages
    assert "/camera/color/image_raw" in {topic for topic, _, _ in received}
    assert set(received) <= set(log_messages(log))
