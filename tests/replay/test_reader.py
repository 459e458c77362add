"""The reader: order, windows, filters, seeking, foreign logs, truncated and damaged files."""

from __future__ import annotations

import io
import logging
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from objnav.messages import convert as c
from recorders.logwriter import Compression, LogWriter, WriterOptions
from replay import LogNotFoundError, LogReader, NotAnMcapError, UnsupportedLogError
from replay.errors import DecodeError
from tests.conftest import write_synthetic
from tests.replay.foreign import write_json_mcap, write_with_mcap_ros2, write_with_rosbags


def test_messages_come_in_log_time_order(synthetic_log: Path) -> None:
    with LogReader(synthetic_log) as reader:
        times = [m.log_time_ns for m in reader.raw_messages()]
        assert times == sorted(times)
        assert len(times) == reader.summary().message_count


def test_window_and_topic_filters(synthetic_log: Path) -> None:
    with LogReader(synthetic_log) as reader:
        start = reader.index.start_ns + 500_000_000
        end = start + 500_000_000
        picked = list(reader.messages(["/odom", "/decision"], start, end))
        everything = list(reader.messages())
    expected = [m for m in everything
                if m.topic in ("/odom", "/decision") and start <= m.log_time_ns < end]
    assert [(m.topic, m.log_time_ns) for m in picked] == [(m.topic, m.log_time_ns) for m in expected]
    assert {m.topic for m in picked} == {"/odom", "/decision"}
    assert all(isinstance(c.odometry_from_msg(m.message), c.Odometry)
               for m in picked if m.topic == "/odom")


def test_a_window_loads_only_the_chunks_it_needs(synthetic_log: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    loaded: list[int] = []
    original = LogReader._chunk_messages

    def counting(self: LogReader, chunk: object) -> object:
        loaded.append(chunk.offset)  # type: ignore[attr-defined]
        return original(self, chunk)  # type: ignore[arg-type]

    monkeypatch.setattr(LogReader, "_chunk_messages", counting)
    with LogReader(synthetic_log) as reader:
        total = len(reader.index.chunks)
        t = reader.index.start_ns + (reader.index.end_ns - reader.index.start_ns) // 2
        first = next(reader.raw_messages(start_ns=t))
        assert first.log_time_ns >= t
    assert total > 5
    assert len(loaded) <= 2


def test_reading_twice_gives_the_same_sequence(synthetic_log: Path) -> None:
    with LogReader(synthetic_log) as a, LogReader(synthetic_log) as b:
        assert [m.data for m in a.raw_messages()] == [m.data for m in b.raw_messages()]


def test_truncated_log_reads_complete_chunks_with_a_warning(
        truncated_log: Path, synthetic_log: Path, caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.WARNING, logger="replay"), LogReader(truncated_log) as reader:
        assert not reader.index.from_summary
        assert reader.index.truncated_at is not None
        assert any("truncated at byte" in w for w in reader.warnings)
        got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
    assert "truncated at byte" in caplog.text
    with LogReader(synthetic_log) as full:
        everything = [(m.topic, m.log_time_ns, m.data) for m in full.raw_messages()]
    assert 0 < len(got) < len(everything)
    # What was read is exactly the start of the full log (per topic, since chunks are cut whole).
    for topic in {t for t, _, _ in got}:
        mine = [x for x in got if x[0] == topic]
        theirs = [x for x in everything if x[0] == topic]
        assert mine == theirs[: len(mine)]


def test_a_damaged_chunk_is_skipped_and_named(tmp_path: Path, synthetic_log: Path) -> None:
    with LogReader(synthetic_log) as reader:
        victim = reader.index.chunks[2]
        total = reader.summary().message_count
    data = bytearray(synthetic_log.read_bytes())
    middle = victim.offset + victim.length // 2
    data[middle:middle + 64] = bytes(64)
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(bytes(data))
    with LogReader(broken, scan=True) as reader:
        assert [offset for offset, _ in reader.index.damaged_chunks] == [victim.offset]
        assert any(f"chunk at byte {victim.offset} skipped" in w for w in reader.warnings)
        assert 0 < sum(1 for _ in reader.messages()) < total


def test_log_from_mcap_ros2_support_with_a_custom_type(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    write_with_mcap_ros2(path)
    with LogReader(path) as reader:
        topics = {t.topic: t for t in reader.topics()}
        assert topics["/reading"].msgtype == "lab_msgs/msg/Reading"
        assert topics["/reading"].count == 10
        readings = [m.message for m in reader.messages(["/reading"])]
        chatter = [m.message.data for m in reader.messages(["/chatter"])]
    assert readings[3].label == "r3" and list(readings[3].values) == [3.0, 1.5]
    assert readings[3].where.x == 3.0
    assert chatter[0] == "hello 0"


def test_log_from_a_rosbags_rosbag2_mcap(tmp_path: Path) -> None:
    path = write_with_rosbags(tmp_path / "bag")
    with LogReader(tmp_path / "bag") as reader:  # the bag directory works like its .mcap
        assert reader.path == path
    with LogReader(path) as reader:
        summary = reader.summary()
        assert summary.profile == "ros2"
        assert {t.topic for t in summary.topics} == {"/chatter", "/imu"}
        imu = [m.message for m in reader.messages(["/imu"])]
    assert [m.angular_velocity.z for m in imu] == [float(i) for i in range(10)]


def test_undecodable_message_is_a_decode_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    with LogWriter(path) as writer:
        writer.write_serialized("/odom", "nav_msgs/msg/Odometry", b"\x00\x01\x00\x00\x01", 5)
    with LogReader(path) as reader:
        message = next(reader.raw_messages())
        with pytest.raises(DecodeError, match=r"/odom.*does not decode as nav_msgs/msg/Odometry"):
            reader.decode(message)


def test_bad_files_are_named_errors(tmp_path: Path) -> None:
    with pytest.raises(LogNotFoundError, match="no such file"):
        LogReader(tmp_path / "missing.mcap")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(NotAnMcapError, match="empty file"):
        LogReader(empty)
    text = tmp_path / "notes.mcap"
    text.write_text("these are not the bytes you are looking for")
    with pytest.raises(NotAnMcapError, match="not an MCAP file"):
        LogReader(text)
    stub = tmp_path / "stub.mcap"
    stub.write_bytes(b"\x89MCA")
    with pytest.raises(NotAnMcapError, match="inside the MCAP magic"):
        LogReader(stub)
    json_log = tmp_path / "json.mcap"
    write_json_mcap(json_log)
    with pytest.raises(UnsupportedLogError, match="/things is encoded as 'json'"):
        LogReader(json_log)


messages_strategy = st.lists(
    st.tuples(st.sampled_from(["/cmd_vel", "/a/twist", "/b/twist"]),
              st.integers(0, 10**12), st.floats(-2, 2), st.floats(-2, 2)),
    min_size=0, max_size=60)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(messages_strategy, st.sampled_from(list(Compression)), st.integers(200, 5000))
def test_property_round_trip(tmp_path: Path, items: list[tuple[str, int, float, float]],
                             compression: Compression, chunk_size: int) -> None:
    path = tmp_path / "prop.mcap"
    options = WriterOptions(compression=compression, chunk_size=chunk_size)
    with LogWriter(path, options, overwrite=True) as writer:
        for topic, t, v, w in items:
            writer.write(topic, c.twist_to_msg(c.Velocity(v, w)), t)
    with LogReader(path) as reader:
        got = [(m.topic, m.log_time_ns, c.twist_from_msg(m.message)) for m in reader.messages()]
        assert reader.summary().message_count == len(items)
    # Log-time order; equal times keep the order they were written in.
    expected = sorted(((topic, t, c.Velocity(v, w)) for topic, t, v, w in items),
                      key=lambda x: x[1])
    assert [(a, b) for a, b, _ in got] == [(a, b) for a, b, _ in expected]
    assert sorted(got, key=repr) == sorted(expected, key=repr)


def _flipped(source: Path, target: Path, at: int, mask: int) -> Path:
    data = bytearray(source.read_bytes())
    data[at] ^= mask
    target.write_bytes(bytes(data))
    return target


def test_a_flipped_summary_offset_is_not_followed(tmp_path: Path, synthetic_log: Path) -> None:
    """One bit in the footer's summary start or in a chunk index entry: the summary is not
    sound (CRC), so the log is scanned instead, and reads whole."""
    from mcap.reader import make_reader

    with open(synthetic_log, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    with LogReader(synthetic_log) as reader:
        everything = [(m.topic, m.log_time_ns, m.data) for m in reader.raw_messages()]
    data = synthetic_log.read_bytes()
    footer = len(data) - 8 - 29
    entry = summary.chunk_indexes[1]
    where = data.rfind(entry.chunk_start_offset.to_bytes(8, "little") +
                       entry.chunk_length.to_bytes(8, "little"))
    assert where > 0
    for n, (at, mask) in enumerate([(footer + 9 + 7, 0x40), (footer + 9 + 2, 0x01),
                                    (where + 6, 0x80), (where + 8 + 5, 0x10)]):
        bad = _flipped(synthetic_log, tmp_path / f"flip{n}.mcap", at, mask)
        with LogReader(bad, quiet=True) as reader:
            assert not reader.index.from_summary
            assert [(m.topic, m.log_time_ns, m.data) for m in reader.raw_messages()] == everything


def test_a_corrupted_message_in_an_uncompressed_log_is_never_read(tmp_path: Path) -> None:
    log = tmp_path / "plain.mcap"
    write_synthetic(log, options=WriterOptions(compression=Compression.NONE, chunk_size=16384))
    with LogReader(log) as reader:
        victim = reader.index.chunks[3]
        everything = [(m.topic, m.log_time_ns, m.data) for m in reader.raw_messages()]
    bad = _flipped(log, tmp_path / "bad.mcap", victim.offset + victim.length - 40, 0x08)
    for scan in (False, True):
        with LogReader(bad, scan=scan, quiet=True) as reader:
            got = [(m.topic, m.log_time_ns, m.data) for m in reader.raw_messages()]
            assert reader.index.from_summary is not scan
            assert any(f"chunk at byte {victim.offset} skipped: chunk CRC mismatch" in w
                       for w in reader.warnings)
        assert set(got) < set(everything) and len(got) < len(everything)


def test_record_lengths_are_checked_against_the_file(tmp_path: Path) -> None:
    from mcap.exceptions import McapError

    from replay.records import read_record

    stream = io.BytesIO(b"\x06" + (1 << 62).to_bytes(8, "little") + b"tiny")
    with pytest.raises(McapError, match="beyond the end of the file"):
        read_record(stream, 0, 13)
