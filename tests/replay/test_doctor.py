from __future__ import annotations

import struct
from pathlib import Path

from replay.doctor import Status, diagnose
from replay.reader import LogReader
from tests.replay.foreign import write_json_mcap, write_with_mcap_ros2, write_with_rosbags


def failed(path: Path) -> dict[str, list[str]]:
    report = diagnose(path)
    problems: dict[str, list[str]] = {}
    for check in report.problems:
        problems.setdefault(check.name, []).append(check.detail)
    return problems


def test_a_good_log_is_healthy(synthetic_log: Path) -> None:
    report = diagnose(synthetic_log)
    assert report.healthy, report.problems
    names = {c.name for c in report.checks}
    assert {"magic and header", "complete file", "chunk CRC and content", "summary CRC",
            "summary and indexes", "messages decode"} <= names
    assert report.messages > 0


def test_foreign_logs_are_healthy(tmp_path: Path) -> None:
    path = tmp_path / "f.mcap"
    write_with_mcap_ros2(path)
    assert diagnose(path).healthy
    assert diagnose(write_with_rosbags(tmp_path / "bag")).healthy


def test_truncated_log(truncated_log: Path) -> None:
    problems = failed(truncated_log)
    assert "truncated at byte" in problems["complete file"][0]
    assert "no footer" in problems["summary and indexes"][0]


def test_flipped_byte_in_a_chunk_fails_its_crc(tmp_path: Path, synthetic_log: Path) -> None:
    with LogReader(synthetic_log) as reader:
        chunk = reader.index.chunks[1]
    data = bytearray(synthetic_log.read_bytes())
    data[chunk.offset + chunk.length - 10] ^= 0xFF
    bad = tmp_path / "flip.mcap"
    bad.write_bytes(bytes(data))
    problems = failed(bad)
    assert any(f"chunk at byte {chunk.offset}" in p for p in problems["chunk CRC and content"])


def test_wrong_statistics_are_found(tmp_path: Path, synthetic_log: Path) -> None:
    from mcap.reader import make_reader

    with open(synthetic_log, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    count = summary.statistics.message_count
    data = bytearray(synthetic_log.read_bytes())
    # The statistics record starts with message_count (u64), then schema_count (u16).
    needle = struct.pack("<Q", count) + struct.pack("<H", summary.statistics.schema_count)
    at = data.rfind(needle)
    assert at > 0
    data[at:at + 8] = struct.pack("<Q", count + 1)
    bad = tmp_path / "stats.mcap"
    bad.write_bytes(bytes(data))
    problems = failed(bad)
    assert "summary CRC" in problems
    assert any(f"statistics count {count + 1}" in p for p in problems["summary and indexes"])


def test_other_encoding_and_undecodable_messages(tmp_path: Path) -> None:
    path = tmp_path / "json.mcap"
    write_json_mcap(path)
    problems = failed(path)
    assert "encoded as 'json'" in problems["profile and encodings"][0]

    from recorders.logwriter import LogWriter

    garbage = tmp_path / "garbage.mcap"
    with LogWriter(garbage) as writer:
        writer.write_serialized("/odom", "nav_msgs/msg/Odometry", b"\x00\x01\x00\x00", 1)
        writer.write_serialized("/odom", "nav_msgs/msg/Odometry", b"\x00\x01\x00\x00", 2)
    problems = failed(garbage)
    assert problems["messages decode"][0].startswith("2 messages on /odom do not decode")


def test_not_an_mcap(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    path.write_text("hello")
    report = diagnose(path)
    assert not report.healthy
    assert report.checks[0].status is Status.FAIL and "not an MCAP file" in report.checks[0].detail


def test_a_log_twice_over_is_not_healthy(tmp_path: Path, synthetic_log: Path) -> None:
    twice = tmp_path / "twice.mcap"
    size = synthetic_log.stat().st_size
    twice.write_bytes(synthetic_log.read_bytes() * 2)
    problems = failed(twice)
    assert problems["complete file"] == [f"{size} bytes after the footer, from byte {size}, are "
                                         "another MCAP log (concatenated files?)"]
    with LogReader(twice, quiet=True) as reader:
        assert reader.summary().trailing is not None


def test_a_flipped_summary_offset_is_named(tmp_path: Path, synthetic_log: Path) -> None:
    data = bytearray(synthetic_log.read_bytes())
    data[len(data) - 8 - 29 + 9 + 6] ^= 0x04  # the footer's summary start, far past the end
    bad = tmp_path / "offset.mcap"
    bad.write_bytes(bytes(data))
    problems = failed(bad)
    assert any("outside the file's data" in p for p in problems["summary and indexes"])
