"""The writer's files: ros2 profile, ros2msg schemas, CDR; readable by independent readers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from objnav.messages import convert as c
from recorders.errors import RecorderError
from recorders.logwriter import (
    Attachment,
    Compression,
    LogExistsError,
    LogWriter,
    RunMetadata,
    WriterError,
    WriterOptions,
)
from replay import LogReader
from tests.conftest import write_synthetic


def test_header_schemas_and_channels_follow_the_contract(synthetic_log: Path) -> None:
    with open(synthetic_log, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {ch.message_encoding for ch in summary.channels.values()} == {"cdr"}
        assert summary.statistics is not None and summary.statistics.message_count > 0


def test_every_message_decodes_with_mcap_ros2_support(synthetic_log: Path) -> None:
    seen: set[str] = set()
    with open(synthetic_log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, decoded in reader.iter_decoded_messages(
                log_time_order=True):
            seen.add(channel.topic)
            if channel.topic == "/camera/color/image_raw":
                assert decoded.encoding == "rgb8"
                assert len(decoded.data) == decoded.height * decoded.step
            if channel.topic == "/decision":
                assert decoded.target == "cup" and decoded.strategy == "synthetic"
            if channel.topic == "/detections":
                for detection in decoded.detections:
                    assert detection.results[0].hypothesis.class_id in ("cup", "chair")
    assert "/corpus/frame" in seen and "/map" in seen and len(seen) == 13


def test_rosbags_opens_the_log(synthetic_log: Path) -> None:
    with AnyReader([synthetic_log]) as reader:
        topics = {conn.topic: conn.msgtype for conn in reader.connections}
        assert topics["/odom"] == "nav_msgs/msg/Odometry"
        assert topics["/decision"] == "objnav_msgs/msg/Decision"
        count = 0
        for connection, _t, raw in reader.messages():
            if connection.topic == "/camera/depth/image_raw":
                msg = reader.deserialize(raw, connection.msgtype)
                assert msg.encoding == "16UC1"
            count += 1
        assert count == reader.message_count


@pytest.mark.parametrize("compression", list(Compression))
def test_compressions_round_trip(tmp_path: Path, compression: Compression) -> None:
    path = tmp_path / f"{compression}.mcap"
    image = np.arange(48 * 64 * 3, dtype=np.uint32).astype(np.uint8).reshape(48, 64, 3)
    with LogWriter(path, WriterOptions(compression=compression, chunk_size=10_000)) as w:
        for i in range(20):
            t = 10**18 + i * 10**8
            w.write("/camera/color/image_raw", c.image_to_msg(image, "rgb8", t, "cam"), t)
    with LogReader(path) as reader:
        summary = reader.summary()
        expected = "none" if compression is Compression.NONE else compression.value
        assert summary.chunks.by_compression == {expected: summary.chunks.count}
        assert summary.chunks.count > 1
        messages = list(reader.messages())
    assert len(messages) == 20
    np.testing.assert_array_equal(c.image_from_msg(messages[-1].message), image)


def test_attachments_and_run_metadata_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    run = RunMetadata(seed=42, target="teddy bear", strategy="semantic", source="sim",
                      scene="apartment", model_hash="abc123", extra={"trial": "3"})
    with LogWriter(path) as writer:
        writer.attach(Attachment("scene.toml", "application/toml", b"[scene]\n", 5, 6))
        writer.attach(Attachment("semantic_model.json", "application/json", b"{}"))
        writer.add_run_metadata(run)
    with LogReader(path) as reader:
        assert reader.run_metadata() == run
        versions = RunMetadata.versions_in(reader.metadata()["objnav.run"])
        assert set(versions) >= {"objnav", "python", "mcap", "rosbags"}
        assert reader.attachment("scene.toml") == b"[scene]\n"
        attachments = list(reader.attachments())
    assert [(a.name, a.log_time, a.create_time) for a in attachments] == [
        ("scene.toml", 5, 6), ("semantic_model.json", 0, 0)]


def test_existing_output_is_never_overwritten_unless_asked(tmp_path: Path) -> None:
    path = tmp_path / "keep.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(LogExistsError, match="exists"):
        LogWriter(path)
    assert path.read_bytes() == b"precious"
    with LogWriter(path, overwrite=True):
        pass
    assert path.read_bytes().startswith(b"\x89MCAP0")


def test_contract_types_are_enforced(tmp_path: Path) -> None:
    with LogWriter(tmp_path / "x.mcap") as writer:
        with pytest.raises(WriterError, match="carries nav_msgs/msg/Odometry"):
            writer.write("/odom", c.twist_to_msg(c.Velocity()), 0)
        writer.write("/my/twist", c.twist_to_msg(c.Velocity()), 0)
        with pytest.raises(WriterError, match="already carries"):
            writer.write("/my/twist", c.odometry_to_msg(c.Odometry(0, c.Pose())), 1)
        with pytest.raises(WriterError, match="negative log time"):
            writer.write("/my/twist", c.twist_to_msg(c.Velocity()), -1)


def test_chunks_close_within_the_flush_interval(tmp_path: Path) -> None:
    path = tmp_path / "slow.mcap"
    # Small messages at 10 Hz for 10 s: far below the chunk size, so only the interval closes chunks.
    with LogWriter(path, WriterOptions(flush_interval_s=1.0)) as writer:
        for i in range(100):
            t = 10**18 + i * 10**8
            writer.write("/cmd_vel", c.twist_to_msg(c.Velocity(0.1, 0.0)), t)
    with LogReader(path) as reader:
        spans = [(ch.end_ns - ch.start_ns) for ch in reader.index.chunks]
    assert len(spans) >= 9
    assert max(spans) <= 1_000_000_000


def test_a_failure_mid_run_leaves_nothing_behind(tmp_path: Path) -> None:
    path = tmp_path / "crash.mcap"
    with pytest.raises(RuntimeError), LogWriter(path) as writer:
        writer.write("/cmd_vel", c.twist_to_msg(c.Velocity(0.1, 0.0)), 5)
        assert writer.temporary.parent == tmp_path and writer.temporary.exists()
        assert not path.exists()  # only renamed into place when whole
        raise RuntimeError("policy crashed")
    assert list(tmp_path.iterdir()) == []


def test_a_live_recorder_keeps_what_it_recorded_when_it_fails(tmp_path: Path) -> None:
    path = tmp_path / "live.mcap"
    with pytest.raises(KeyboardInterrupt), LogWriter(path, keep_on_error=True) as writer:
        writer.write("/cmd_vel", c.twist_to_msg(c.Velocity(0.1, 0.0)), 5)
        raise KeyboardInterrupt
    with LogReader(path) as reader:
        assert reader.index.from_summary
        assert reader.summary().message_count == 1
    assert [p.name for p in tmp_path.iterdir()] == ["live.mcap"]


def test_an_input_is_refused_even_with_overwrite(tmp_path: Path) -> None:
    source = tmp_path / "source.mcap"
    source.write_bytes(b"input")
    link = tmp_path / "link.mcap"
    link.symlink_to(source)
    for output in (source, link):
        with pytest.raises(RecorderError, match="is one of the inputs"):
            LogWriter(output, overwrite=True, inputs=[source])
    assert source.read_bytes() == b"input"


def test_two_writers_on_one_path_leave_one_whole_log(tmp_path: Path) -> None:
    path = tmp_path / "race.mcap"
    first = LogWriter(path, overwrite=True)
    second = LogWriter(path, overwrite=True)
    assert first.temporary != second.temporary
    for number, writer in enumerate((first, second)):
        for i in range(50):
            writer.write("/cmd_vel", c.twist_to_msg(c.Velocity(0.1 * number, 0.0)), i)
    first.close()
    second.close()
    with LogReader(path) as reader:
        assert reader.index.from_summary and reader.summary().message_count == 50
    assert [p.name for p in tmp_path.iterdir()] == ["race.mcap"]
    # Without overwrite the second one to finish is refused, never mixed in.
    other = tmp_path / "other.mcap"
    a, b = LogWriter(other), LogWriter(other)
    a.close()
    with pytest.raises(LogExistsError, match="appeared while it was being written"):
        b.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.mcap", "race.mcap"]


def _slow_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every call to the writer's clock is two seconds after the one before (a busy machine)."""
    now = [0.0]

    def monotonic() -> float:
        now[0] += 2.0
        return now[0]

    monkeypatch.setattr("recorders.logwriter.writer.time.monotonic", monotonic)


def _chunks(path: Path) -> int:
    with LogReader(path) as reader:
        return reader.summary().chunks.count


def test_chunks_close_on_log_time_only_unless_live(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    def write(path: Path, options: WriterOptions) -> None:
        with LogWriter(path, options) as writer:
            for i in range(20):  # 20 messages over 0.19 s of log time
                writer.write("/cmd_vel", c.twist_to_msg(c.Velocity(0.1, 0.0)), i * 10_000_000)

    write(tmp_path / "calm.mcap", WriterOptions())
    _slow_clock(monkeypatch)
    write(tmp_path / "busy.mcap", WriterOptions())
    write(tmp_path / "live.mcap", WriterOptions(wall_clock_flush=True))
    assert (tmp_path / "calm.mcap").read_bytes() == (tmp_path / "busy.mcap").read_bytes()
    assert _chunks(tmp_path / "busy.mcap") == 1
    assert _chunks(tmp_path / "live.mcap") > 1  # the live recorder flushes on the wall clock


def test_same_input_gives_the_same_bytes(tmp_path: Path) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_synthetic(a)
    write_synthetic(b)
    assert a.read_bytes() == b.read_bytes()
