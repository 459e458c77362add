"""`objnav detect`: a log's detections re-made by a TorchScript detector, everything else
copied byte for byte; depth paired by stamp; one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from objnav.episode import EpisodeConfig
from objnav.hashing import file_sha256
from objnav.messages import Topic, deserialize, serialize
from objnav.messages import convert as c
from objnav.messages.annotations import annotations_from_msg, annotations_msg, label
from objnav.perception import TorchScriptConfig, TorchScriptDetector
from objnav.perception.letterbox import fit_image
from objnav.perception.regions import box_pixels
from objnav.world.camera import CameraConfig
from recorders.logwriter import RUN_METADATA, LogWriter, RunMetadata
from recorders.sim.episode import run_episode
from replay.detect import run_detector
from replay.engine import replay_log
from replay.modes import Nodes
from replay.reader import LogReader
from tests.objnav.cli.test_cli import assert_one_line_error
from tests.objnav.cli.test_cli import run as cli
from tests.objnav.perception import models
from tests.replay.foreign import CUSTOM_MSGDEF

CUP_BOX = (28.0, 22.0, 36.0, 26.0)  # CentredYolo's 16 x 8 input box, for 64 x 48 into 128
CHAIR_BOX = (28.5, 22.0, 36.5, 26.0)
T0 = 1_000_000_000


@pytest.fixture(scope="module")
def weights(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return models.save(models.CentredYolo(), tmp_path_factory.mktemp("detect") / "centred.pt",
                       {"imgsz": [128, 128]})


def by_topic(path: Path) -> dict[str, list[tuple[int, int, bytes]]]:
    found: dict[str, list[tuple[int, int, bytes]]] = {}
    with LogReader(path) as reader:
        for m in reader.raw_messages():
            found.setdefault(m.topic, []).append((m.log_time_ns, m.publish_time_ns, m.data))
    return found


def test_detections_replaced_and_everything_else_copied(
        capsys: pytest.CaptureFixture[str], synthetic_log: Path, weights: Path,
        tmp_path: Path) -> None:
    out = tmp_path / "detected.mcap"
    code, stdout, _ = cli(capsys, "detect", synthetic_log, "-o", out, "--weights", weights)
    assert code == 0, stdout
    assert "torchscript on 20 frames (20 with depth)" in stdout and "40 detections" in stdout
    assert "20 /detections messages replaced" in stdout
    source, new = by_topic(synthetic_log), by_topic(out)
    assert set(new) == set(source) | {Topic.DETECTION_ANNOTATIONS}
    for topic in source:
        if topic != Topic.DETECTIONS:
            assert new[topic] == source[topic], topic  # times and bytes
    assert new[Topic.DETECTIONS] != source[Topic.DETECTIONS]
    with LogReader(synthetic_log) as reader:
        images = list(reader.messages([Topic.COLOR_IMAGE, Topic.DEPTH_IMAGE,
                                       Topic.CAMERA_INFO]))
        attachments = [(a.name, bytes(a.data)) for a in reader.attachments()]
        source_record = reader.metadata()[RUN_METADATA]
    colour = [m for m in images if m.topic == Topic.COLOR_IMAGE]
    depth = {c.time_from_msg(m.message.header.stamp): c.image_from_msg(m.message)
             for m in images if m.topic == Topic.DEPTH_IMAGE}
    k = c.camera_info_from_msg(next(m for m in images if m.topic == Topic.CAMERA_INFO).message)
    with LogReader(out) as reader:
        detections = list(reader.messages([Topic.DETECTIONS]))
        drawn = list(reader.messages([Topic.DETECTION_ANNOTATIONS]))
        assert [(a.name, bytes(a.data)) for a in reader.attachments()] == attachments
        run = reader.run_metadata()
        record = reader.metadata()[RUN_METADATA]
    assert len(detections) == len(colour) == len(drawn) == 20
    for message, boxes in zip(detections, drawn, strict=True):
        assert boxes.log_time_ns == message.log_time_ns
        assert boxes.data == serialize(annotations_msg(message.message))
        assert [a.label for a in annotations_from_msg(boxes.message)] == [
            label(d) for d in c.detections_from_msg(message.message)]
    for image, message in zip(colour, detections, strict=True):
        stamp = c.time_from_msg(image.message.header.stamp)
        assert message.log_time_ns == image.log_time_ns
        assert c.time_from_msg(message.message.header.stamp) == stamp
        assert message.message.header.frame_id == image.message.header.frame_id == "camera"
        chair, cup = c.detections_from_msg(message.message)
        canvas, _ = fit_image(c.image_from_msg(image.message), (128, 128))
        assert (chair.class_name, cup.class_name) == ("chair", "cup")
        assert cup.score == pytest.approx(canvas.mean() / 255, abs=1e-5)
        assert cup.box == pytest.approx(CUP_BOX) and chair.box == pytest.approx(CHAIR_BOX)
        region = depth[stamp][box_pixels(CUP_BOX, (48, 64))]
        z = float(np.median(region[region > 0])) / 1000
        assert cup.pixels == 32 and cup.position == pytest.approx(
            ((31.5 - k.cx) * z / k.fx, (23.5 - k.cy) * z / k.fy, z))
    assert run is not None and run.seed == 7 and run.source == "synthetic"
    assert run.extra["detect.detector"] == "torchscript"
    assert run.extra["detect.weights_sha256"] == file_sha256(weights)
    assert run.extra["detect.source_sha256"] == file_sha256(synthetic_log)
    assert run.extra["detect.input_size"] == "128x128" and run.extra["detect.frames"] == "20"
    assert RunMetadata.versions_in(record) == RunMetadata.versions_in(source_record)


def test_the_same_detection_gives_the_same_bytes(capsys: pytest.CaptureFixture[str],
                                                 synthetic_log: Path, weights: Path,
                                                 tmp_path: Path) -> None:
    first, second = tmp_path / "a.mcap", tmp_path / "b.mcap"
    for out in (first, second):
        assert cli(capsys, "detect", synthetic_log, "-o", out, "--weights", weights)[0] == 0
    assert first.read_bytes() == second.read_bytes()
    assert cli(capsys, "detect", synthetic_log, "-o", second, "--weights", weights,
               "--threshold", "0.95", "--force")[0] == 0
    assert first.read_bytes() != second.read_bytes()
    with LogReader(second) as reader:
        assert all(not m.message.detections for m in reader.messages([Topic.DETECTIONS]))


def test_errors_are_one_line(capsys: pytest.CaptureFixture[str], synthetic_log: Path,
                             weights: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.mcap"
    out.write_bytes(b"keep me")
    code, _, err = cli(capsys, "detect", synthetic_log, "-o", out, "--weights", weights)
    assert_one_line_error(code, err, str(out), "exists", "--force")
    assert out.read_bytes() == b"keep me"
    missing = tmp_path / "yolov8n.torchscript"
    code, _, err = cli(capsys, "detect", synthetic_log, "-o", out, "--weights", missing, "--force")
    assert_one_line_error(code, err, str(missing), "no such weights file")
    bad = models.save(models.BadShape(), tmp_path / "bad.pt")
    code, _, err = cli(capsys, "detect", synthetic_log, "-o", out, "--weights", bad, "--force",
                       "--input-size", "64")
    assert_one_line_error(code, err, str(bad), "output (10, 7) matches neither", "--layout")
    bad.unlink()
    odometry_only = tmp_path / "odom.mcap"
    with LogReader(synthetic_log) as reader, LogWriter(odometry_only) as writer:
        for m in reader.raw_messages([Topic.ODOM]):
            writer.write_serialized(m.topic, m.msgtype, m.data, m.log_time_ns)
    code, _, err = cli(capsys, "detect", odometry_only, "-o", out, "--weights", weights, "--force")
    assert_one_line_error(code, err, str(odometry_only), "no colour images")
    code, _, err = cli(capsys, "detect", synthetic_log, "-o", synthetic_log, "--weights", weights,
                       "--force")
    assert_one_line_error(code, err, "is one of the inputs")
    code, _, err = cli(capsys, "detect", synthetic_log, "-o", tmp_path / "no" / "x.mcap",
                       "--weights", weights)
    assert_one_line_error(code, err, "does not exist")
    code, _, err = cli(capsys, "detect", synthetic_log, "-o", out, "--weights", weights,
                       "--detector", "oracle")
    assert code == 2 and "invalid choice" in err
    assert out.read_bytes() == b"keep me"
    # No partial files left behind (run.mcap is the synthetic log).
    assert sorted(p.name for p in tmp_path.iterdir()) == ["odom.mcap", "out.mcap", "run.mcap"]


def _paired_log(path: Path) -> None:
    """Colour at 0, 100 and 200 ms (bgr8); depth at +5 ms (half size) and +130 ms; camera
    info only after the first image."""
    k = c.Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
    bgr = np.zeros((48, 64, 3), np.uint8)
    bgr[:, :, 0] = 200  # blue, in BGR order
    with LogWriter(path) as writer:
        for i in range(3):
            t = T0 + i * 100_000_000
            writer.write(Topic.COLOR_IMAGE, c.image_to_msg(bgr, c.ImageEncoding.BGR8, t, "cam"), t)
            if i == 0:
                writer.write(Topic.CAMERA_INFO, c.camera_info_to_msg(k, t + 1, "cam"), t + 1)
                depth = np.full((24, 32), 2500, np.uint16)
                writer.write(Topic.DEPTH_IMAGE, c.image_to_msg(
                    depth, c.ImageEncoding.TYPE_16UC1, t + 5_000_000, "cam"), t + 5_000_000)
            if i == 1:
                depth = np.full((48, 64), 1200, np.uint16)
                writer.write(Topic.DEPTH_IMAGE, c.image_to_msg(
                    depth, c.ImageEncoding.TYPE_16UC1, t + 30_000_000, "cam"), t + 30_000_000)


class Recording:
    """A detector that keeps the frames it was given (and detects nothing)."""

    def __init__(self) -> None:
        self.frames: list[object] = []

    @property
    def kind(self) -> object:
        from objnav.perception import DetectorKind

        return DetectorKind.TORCHSCRIPT

    @property
    def needs_instances(self) -> bool:
        return False

    def detect(self, frame: object) -> list[c.Detection]:
        self.frames.append(frame)
        return []


def test_depth_is_paired_by_the_nearest_stamp_within_the_tolerance(tmp_path: Path,
                                                                   weights: Path) -> None:
    path = tmp_path / "paired.mcap"
    _paired_log(path)
    with LogReader(path) as reader:
        results = run_detector(reader, TorchScriptDetector(TorchScriptConfig(weights)))
        assert [r.with_depth for r in results] == [True, False, False]
        assert [r.stamp_ns - T0 for r in results] == [0, 100_000_000, 200_000_000]
        cup = next(d for d in results[0].detections if d.class_name == "cup")
        assert cup.position is not None and cup.position[2] == 2.5  # half-size depth, resized
        assert all(d.position is None for r in results[1:] for d in r.detections)
        seen = Recording()
        wide = run_detector(reader, seen, max_depth_offset_s=0.05)  # type: ignore[arg-type]
    assert [r.with_depth for r in wide] == [True, True, False]
    rgb = seen.frames[0].rgb  # type: ignore[attr-defined]
    assert rgb.shape == (48, 64, 3) and (rgb[:, :, 2] == 200).all() and (rgb[:, :, 0] == 0).all()
    # The first image came before the camera info and still has its intrinsics.
    assert seen.frames[0].intrinsics.fx == 50.0  # type: ignore[attr-defined]
    assert seen.frames[1].depth_mm[0, 0] == 1200  # type: ignore[attr-defined]


def test_a_policy_replay_runs_on_the_new_detections(capsys: pytest.CaptureFixture[str],
                                                    tmp_path: Path, weights: Path) -> None:
    sim = tmp_path / "sim.mcap"
    with LogWriter(sim) as writer:
        outcome = run_episode(EpisodeConfig(seed=2, max_time_s=4.0,
                                            camera=CameraConfig(width=64, height=48)), writer)
    assert not outcome.target_seen
    out = tmp_path / "detected.mcap"
    assert cli(capsys, "detect", sim, "-o", out, "--weights", weights)[0] == 0
    with LogReader(out) as reader:
        result = replay_log(reader, nodes=Nodes.POLICY)
        drawn = [(m.log_time_ns, m.data) for m in reader.raw_messages([Topic.DETECTION_ANNOTATIONS])]
        frames = sum(1 for _ in reader.raw_messages([Topic.COLOR_IMAGE]))
    # The sim log's own annotations (of the oracle's empty detections) gave way to the new ones,
    # which a replay on the new detections draws again to the same bytes.
    assert len(drawn) == frames and all(b"cup" in data for _, data in drawn)
    assert [(o.log_time_ns, o.data) for o in result.outputs
            if o.topic == Topic.DETECTION_ANNOTATIONS] == drawn
    decisions = [c.decision_from_msg(deserialize(o.data, o.msgtype)) for o in result.outputs
                 if o.topic == Topic.DECISION]
    # The oracle never saw the cup; the new detector sees one in every frame, and the policy,
    # replayed on the new detections, goes for it.
    assert any(d.chosen_class == "cup" for d in decisions)


def test_topics_of_types_objnav_does_not_know_keep_their_schema(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, weights: Path) -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(CUSTOM_MSGDEF, "lab_msgs/msg/Reading"))
    reading = store.types["lab_msgs/msg/Reading"]
    point = store.types["geometry_msgs/msg/Point"]
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        images = writer.add_connection(Topic.COLOR_IMAGE.value, "sensor_msgs/msg/Image", typestore=store)
        readings = writer.add_connection("/reading", reading.__msgtype__, typestore=store)
        for i in range(3):
            t = T0 + i * 100_000_000
            rgb = np.full((48, 64, 3), 150, np.uint8)
            writer.write(images, t, serialize(c.image_to_msg(rgb, c.ImageEncoding.RGB8, t, "cam")))
            writer.write(readings, t + 1, store.serialize_cdr(
                reading(label=f"r{i}", values=np.array([i, 0.5]), where=point(x=1.0, y=2.0, z=3.0)),
                reading.__msgtype__))
    out = tmp_path / "out.mcap"
    assert cli(capsys, "detect", bag, "-o", out, "--weights", weights)[0] == 0
    with LogReader(bag) as source, LogReader(out) as new:
        assert [m.data for m in new.raw_messages(["/reading"])] == [
            m.data for m in source.raw_messages(["/reading"])]
        schemas = [{s.name: s.data for s in log.index.schemas.values()} for log in (source, new)]
        assert schemas[1]["lab_msgs/msg/Reading"] == schemas[0]["lab_msgs/msg/Reading"]
        assert [m.message.label for m in new.messages(["/reading"])] == ["r0", "r1", "r2"]
        assert len(list(new.raw_messages([Topic.DETECTIONS]))) == 3
