"""Partial replay from a time T: the state before T rebuilt from the start or from a snapshot,
outputs and verification from T on."""

from __future__ import annotations

import pickle
from dataclasses import replace
from pathlib import Path

import pytest

from objnav.cli.main import main
from objnav.messages import Topic
from recorders.logwriter import Attachment, LogWriter, WriterOptions
from replay.changes import Changes
from replay.engine import Snapshots, replay_log
from replay.modes import Nodes
from replay.reader import LogReader
from replay.snapshot import (
    SNAPSHOT_FORMAT,
    SnapshotError,
    SnapshotHeader,
    dumps_state,
    loads_state,
    read_header,
    write_snapshot,
)
from replay.verify import verify

NS = 1_000_000_000


@pytest.fixture(scope="module")
def full(short_sim_log: Path) -> list[tuple[str, int, bytes]]:
    with LogReader(short_sim_log) as reader:
        return [(o.topic, o.log_time_ns, o.data) for o in replay_log(reader).outputs]


def test_partial_replay_equals_the_tail_of_a_full_one(short_sim_log: Path,
                                                      full: list[tuple[str, int, bytes]]) -> None:
    with LogReader(short_sim_log) as reader:
        start = reader.index.start_ns + round(5.05 * NS)
        result = replay_log(reader, start_ns=start)
        report = verify(reader, result)
    assert [(o.topic, o.log_time_ns, o.data) for o in result.outputs] == [
        o for o in full if o[1] >= start]
    assert result.fast_forwarded > 0 and result.inputs > 0 and result.resumed_from is None
    assert report.identical
    # Only what was logged from T on is compared: fewer matches than the whole log holds.
    assert sum(t.matched for t in report.topics) == len(result.outputs) < len(full)


def altered(source: Path, target: Path, topic: str, at_ns: int) -> Path:
    """``source`` with the last byte of the first ``topic`` message at or after ``at_ns`` flipped."""
    with LogReader(source) as reader, LogWriter(target) as writer:
        for attachment in reader.attachments():
            writer.attach(Attachment(attachment.name, attachment.media_type, bytes(attachment.data)))
        done = False
        for message in reader.raw_messages():
            data = message.data
            if not done and message.topic == topic and message.log_time_ns >= at_ns:
                data, done = data[:-1] + bytes([data[-1] ^ 0x40]), True
            writer.write_serialized(message.topic, message.msgtype, data, message.log_time_ns)
    return target


def test_a_truncated_log_verifies_up_to_its_last_complete_input(short_sim_log: Path,
                                                                tmp_path: Path) -> None:
    """Small chunks put a frame and the outputs it made in different chunks: a cut between them
    must not read as outputs the replay made but the log lacks."""
    whole = tmp_path / "small-chunks.mcap"
    with LogReader(short_sim_log) as reader, LogWriter(whole, WriterOptions(chunk_size=8192)) as writer:
        for attachment in reader.attachments():
            writer.attach(Attachment(attachment.name, attachment.media_type, bytes(attachment.data)))
        for message in reader.raw_messages():
            writer.write_serialized(message.topic, message.msgtype, message.data,
                                    message.log_time_ns)
    with LogReader(whole) as reader:
        chunks = reader.index.chunks
        everything = [(m.topic, m.log_time_ns) for m in reader.raw_messages()]
    data = whole.read_bytes()
    separated = 0
    for chunk in chunks[len(chunks) // 3: len(chunks) // 3 + 6]:
        cut = tmp_path / "cut.mcap"
        cut.write_bytes(data[: chunk.offset + chunk.length + 5])
        with LogReader(cut, quiet=True) as reader:
            kept = [(m.topic, m.log_time_ns) for m in reader.raw_messages()]
            last_input = max(t for topic, t in kept if topic == Topic.COLOR_IMAGE)
            lost = [x for x in everything if x not in kept and x[1] == last_input]
            separated += any(topic == Topic.DETECTIONS for topic, _ in lost)
            assert verify(reader, replay_log(reader)).identical
    assert separated  # at least one cut fell between a frame and its detections


def test_verify_from_t_ignores_what_came_before(short_sim_log: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    with LogReader(short_sim_log) as reader:
        origin = reader.index.start_ns
    early = altered(short_sim_log, tmp_path / "early.mcap", Topic.CMD_VEL, origin + 2 * NS)
    assert main(["replay", str(early), "--verify"]) == 1
    assert main(["replay", str(early), "--verify", "--start", "3"]) == 0
    # The same time as a UNIX time, as objnav log cat takes it.
    assert main(["replay", str(early), "--verify", "--start", f"{origin / NS + 3:.3f}"]) == 0
    text = capsys.readouterr().out
    assert "from 3.000 s on (state before it rebuilt from the start" in text
    late = altered(short_sim_log, tmp_path / "late.mcap", Topic.CMD_VEL, origin + 6 * NS)
    assert main(["replay", str(late), "--verify", "--start", "3"]) == 1
    assert "first divergence: mismatch on /cmd_vel" in capsys.readouterr().out


def test_snapshots_resume_to_the_same_bytes(short_sim_log: Path, tmp_path: Path,
                                            full: list[tuple[str, int, bytes]]) -> None:
    folder = tmp_path / "snapshots"
    folder.mkdir()
    with LogReader(short_sim_log) as reader:
        origin = reader.index.start_ns
        written = replay_log(reader, snapshots=Snapshots(folder, every_s=2.0))
        assert [(o.topic, o.log_time_ns, o.data) for o in written.outputs] == full
        times = [read_header(p).time_ns - origin for p in written.snapshots_written]
        assert times == [2 * NS, 4 * NS, 6 * NS, 8 * NS]  # the log ends at 8 s
        for nodes in (Nodes.ALL, Nodes.POLICY):
            if nodes is Nodes.POLICY:
                replay_log(reader, nodes=nodes, snapshots=Snapshots(folder, every_s=2.0))
                expected = [(o.topic, o.log_time_ns, o.data)
                            for o in replay_log(reader, nodes=nodes).outputs]
            else:
                expected = full
            start = origin + round(5.3 * NS)
            resumed = replay_log(reader, nodes=nodes, start_ns=start, snapshots=Snapshots(folder))
            assert resumed.resumed_from is not None
            assert read_header(resumed.resumed_from).time_ns == origin + 4 * NS
            assert [(o.topic, o.log_time_ns, o.data) for o in resumed.outputs] == [
                o for o in expected if o[1] >= start]
            assert verify(reader, resumed, nodes).identical
        # Another brain (a changed setting) does not use these snapshots.
        other = replay_log(reader, Changes(settings=(("oracle.min_pixels", "60"),)),
                           start_ns=origin + 5 * NS, snapshots=Snapshots(folder))
        assert other.resumed_from is None


def test_snapshot_cli_and_a_partial_log_that_verifies_again(short_sim_log: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "snaps"
    assert main(["replay", str(short_sim_log), "--snapshots", str(folder),
                 "--snapshot-every", "3"]) == 1
    assert "no such folder" in capsys.readouterr().err
    folder.mkdir()
    assert main(["replay", str(short_sim_log), "--snapshots", str(folder),
                 "--snapshot-every", "3"]) == 0
    assert "2 snapshots in" in capsys.readouterr().out
    out = tmp_path / "tail.mcap"
    assert main(["replay", str(short_sim_log), "--start", "4", "--snapshots", str(folder),
                 "-o", str(out)]) == 0
    assert "resumed from" in capsys.readouterr().out
    with LogReader(out) as reader:
        start = int(reader.metadata()["objnav.replay"]["start_ns"])
        assert start == reader.index.start_ns + 4 * NS
        assert min(m.log_time_ns for m in reader.raw_messages([Topic.CMD_VEL])) >= start
    # The partial log holds every input, and verifies from the start it records.
    assert main(["replay", str(out), "--verify"]) == 0
    assert main(["replay", str(short_sim_log), "--snapshot-every", "3"]) == 1
    assert "needs --snapshots" in capsys.readouterr().err


def test_snapshot_header_round_trip_and_damage(tmp_path: Path) -> None:
    header = SnapshotHeader("a" * 64, "b" * 64, 1_700_000_004_000_000_000, 123)
    assert SnapshotHeader.from_json(header.to_json(), "x") == header
    path = write_snapshot(tmp_path, header, {"state": [1, 2]}, {})
    written = read_header(path)
    assert written.payload_sha256 and replace(written, payload_sha256="") == header
    with pytest.raises(SnapshotError, match="snapshot format 9"):
        SnapshotHeader.from_json(header.to_json().replace(f'"format": {SNAPSHOT_FORMAT}',
                                                           '"format": 9'), "x")
    (tmp_path / "junk.snapshot").write_bytes(b"not one")
    with pytest.raises(SnapshotError, match=r"junk\.snapshot: not an objnav snapshot"):
        read_header(tmp_path / "junk.snapshot")


def test_externals_are_referred_to_not_stored() -> None:
    big = list(range(10_000))
    data = dumps_state({"model": big, "x": 1}, {"model": big})
    assert len(data) < 200
    restored = loads_state(data, {"model": "rebuilt"}, "test")
    assert restored == {"model": "rebuilt", "x": 1}
    with pytest.raises(SnapshotError, match="refers to 'model'"):
        loads_state(data, {}, "test")
    with pytest.raises(SnapshotError, match="does not pickle"):
        dumps_state(lambda: None, {})
    assert pickle.loads(dumps_state({"plain": 2}, {})) == {"plain": 2}
