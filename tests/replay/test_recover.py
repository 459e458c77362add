from __future__ import annotations

from pathlib import Path

import pytest

from recorders.logwriter import Compression, WriterOptions
from replay.doctor import diagnose
from replay.errors import ReplayError
from replay.reader import LogReader
from replay.recover import recover
from tests.conftest import write_synthetic


def test_recover_truncated_log(tmp_path: Path, truncated_log: Path, synthetic_log: Path) -> None:
    out = tmp_path / "saved.mcap"
    report = recover(truncated_log, out)
    assert report.truncated_at is not None and report.bytes_unread > 0
    assert diagnose(out).healthy
    with LogReader(truncated_log) as damaged, LogReader(out) as saved:
        before = [(m.topic, m.log_time_ns, m.data) for m in damaged.raw_messages()]
        after = [(m.topic, m.log_time_ns, m.data) for m in saved.raw_messages()]
        assert saved.index.from_summary
        assert saved.run_metadata() is not None
        assert saved.attachment("config.json") is not None
    assert after == before
    assert report.messages_saved == len(before) > 0
    with LogReader(synthetic_log) as full:
        assert len(after) < full.summary().message_count


def test_recover_keeps_every_message_of_a_whole_log(tmp_path: Path, synthetic_log: Path) -> None:
    out = tmp_path / "copy.mcap"
    report = recover(synthetic_log, out)
    with LogReader(synthetic_log) as a:
        assert report.messages_saved == a.summary().message_count
    assert report.truncated_at is None


def test_recover_never_overwrites(tmp_path: Path, truncated_log: Path) -> None:
    out = tmp_path / "exists.mcap"
    out.write_bytes(b"mine")
    with pytest.raises(ReplayError, match="exists"):
        recover(truncated_log, out)
    assert out.read_bytes() == b"mine"
    recover(truncated_log, out, overwrite=True)
    assert diagnose(out).healthy
    with pytest.raises(ReplayError, match="is the log being recovered"):
        recover(out, out, overwrite=True)
    assert not list(tmp_path.glob(".*partial"))


def test_failed_recovery_leaves_no_partial_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not mcap at all")
    with pytest.raises(ReplayError):
        recover(bad, tmp_path / "out.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.mcap"]


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    with LogReader(path, quiet=True) as reader:
        return [(m.topic, m.log_time_ns, m.data) for m in reader.raw_messages()]


def _chunk_messages(path: Path, skip: set[int]) -> list[tuple[str, int, bytes]]:
    """The messages of every chunk of ``path`` but those at the offsets in ``skip``."""
    with LogReader(path) as reader:
        topics = {cid: channel.topic for cid, channel in reader.index.channels.items()}
        return sorted((topics[m.channel_id], m.log_time, bytes(m.data))
                      for chunk in reader.index.chunks if chunk.offset not in skip
                      for m in reader._chunk_messages(chunk))


def test_recover_goes_on_after_a_zeroed_block_across_a_chunk_boundary(
        tmp_path: Path, synthetic_log: Path) -> None:
    with LogReader(synthetic_log) as reader:
        first, second = reader.index.chunks[3], reader.index.chunks[4]
    boundary = first.offset + first.length
    assert second.offset > boundary  # message indexes lie between the two chunks
    data = bytearray(synthetic_log.read_bytes())
    data[boundary - 2048:boundary + 2048] = bytes(4096)
    damaged = tmp_path / "zeroed.mcap"
    damaged.write_bytes(bytes(data))
    report = recover(damaged, tmp_path / "out.mcap")
    lost = {c.offset for c in (first, second) if c.offset + c.length > boundary - 2048
            and c.offset < boundary + 2048}
    assert sorted(_messages(tmp_path / "out.mcap")) == _chunk_messages(synthetic_log, lost)
    assert report.chunks_damaged >= 1 and report.bytes_skipped > 0


def test_recover_reads_a_chunk_with_a_damaged_length_through_the_summary(
        tmp_path: Path, synthetic_log: Path) -> None:
    with LogReader(synthetic_log) as reader:
        victim = reader.index.chunks[2]
    data = bytearray(synthetic_log.read_bytes())
    data[victim.offset + 3] ^= 0x10  # the length field: 1 MiB more than the record holds
    damaged = tmp_path / "length.mcap"
    damaged.write_bytes(bytes(data))
    recover(damaged, tmp_path / "out.mcap")
    assert sorted(_messages(tmp_path / "out.mcap")) == sorted(_messages(synthetic_log))
    with LogReader(damaged, scan=True) as reader:  # the walk stops at it; the index finds it
        assert victim.offset in {c.offset for c in reader.index.chunks}


def test_a_lost_channel_record_drops_only_its_messages(tmp_path: Path) -> None:
    """objnav's writer puts every channel record in the first chunk. Damaged there, the
    summary's copies stand in; with the summary cut off too, an uncompressed chunk's records
    still name the channels (and recover says so); a zstd chunk that does not decompress
    names none, and the messages are dropped and counted."""
    for compression in (Compression.NONE, Compression.ZSTD):
        log = tmp_path / f"{compression}.mcap"
        write_synthetic(log, options=WriterOptions(compression=compression, chunk_size=64 * 1024))
        with LogReader(log) as reader:
            first = reader.index.chunks[0]
        data = bytearray(log.read_bytes())
        data[first.offset + first.length - 3] ^= 0x01
        expected = _chunk_messages(log, {first.offset})
        whole = tmp_path / "whole.mcap"
        whole.write_bytes(bytes(data))
        recover(whole, tmp_path / "out.mcap", overwrite=True)
        assert sorted(_messages(tmp_path / "out.mcap")) == expected
        cut = tmp_path / "cut.mcap"
        cut.write_bytes(bytes(data[: len(data) * 3 // 4]))
        report = recover(cut, tmp_path / "out.mcap", overwrite=True)
        saved = sorted(_messages(tmp_path / "out.mcap"))
        assert set(saved) <= set(expected)
        if compression is Compression.NONE:
            assert report.messages_saved == len(saved) > 0 and report.messages_dropped == 0
            assert any("taken from it" in n for s in report.segments for n in s.notes)
        else:
            assert report.messages_saved == 0
            with LogReader(cut, quiet=True) as reader:
                assert report.messages_dropped == reader.index.dropped_count > 0


def test_recover_saves_both_of_two_concatenated_logs(tmp_path: Path, synthetic_log: Path,
                                                     truncated_log: Path) -> None:
    joined = tmp_path / "joined.mcap"
    joined.write_bytes(synthetic_log.read_bytes() + synthetic_log.read_bytes())
    report = recover(joined, tmp_path / "out.mcap")
    one = _messages(synthetic_log)
    assert [s.offset for s in report.segments] == [0, synthetic_log.stat().st_size]
    assert report.messages_saved == 2 * len(one)
    assert sorted(_messages(tmp_path / "out.mcap")) == sorted(one + one)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(synthetic_log.read_bytes() + b"not a log" * 10)
    assert recover(junk, tmp_path / "out2.mcap").trailing_junk == 90
