from __future__ import annotations

from pathlib import Path

import pytest

from replay.doctor import diagnose
from replay.errors import ReplayError
from replay.reader import LogReader
from replay.recover import recover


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
