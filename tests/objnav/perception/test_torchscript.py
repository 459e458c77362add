"""The TorchScript detector on tiny TorchScript modules saved in the test: hand-weighted ones
whose detections are known exactly, and a randomly initialised one."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import torch

from objnav.coco import COCO_CLASSES
from objnav.detector_kinds import YoloLayout
from objnav.hashing import file_sha256
from objnav.messages.convert import Intrinsics
from objnav.perception import (
    DETECTORS,
    CameraFrame,
    DetectorKind,
    LearnedOptions,
    TorchScriptConfig,
    TorchScriptDetector,
    build_detector,
)
from objnav.perception.errors import PerceptionError
from objnav.perception.yolo import decode
from tests.objnav.perception import models

K = Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)
GREY = 153
# The 64 x 48 grey image letterboxed to 128 x 128: 96 image rows, 32 rows of padding (114).
LETTERBOXED_MEAN = (96 * GREY + 32 * 114) / (128 * 255)
CUP_BOX = (28.0, 22.0, 36.0, 26.0)  # the centred 16 x 8 input box, at scale 2, offset 16
CHAIR_BOX = (28.5, 22.0, 36.5, 26.0)  # one input pixel to the right


def frame(value: int = GREY, depth: np.ndarray | None = None) -> CameraFrame:
    rgb = np.full((48, 64, 3), value, np.uint8)
    return CameraFrame(5, K, rgb, np.zeros((48, 64), np.uint16) if depth is None else depth)


def measured_depth() -> np.ndarray:
    depth = np.full((48, 64), 1000, np.uint16)
    depth[22:26, 28:36] = 3000
    depth[22, 28:32] = 0  # no reading
    depth[23, 28:31] = 9000  # background caught by the box: the median ignores it
    return depth


@pytest.fixture(scope="module")
def weights(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("weights")
    names = {"0": "Mug", "1": "sofa", "2": "door"}
    return {
        "v8": models.save(models.CentredYolo(), folder / "v8.pt"),
        "v5": models.save(models.CentredYolo(objectness=True), folder / "v5.pt"),
        "weak": models.save(models.Weak(), folder / "weak.pt"),
        "imgsz": models.save(models.CentredYolo(), folder / "imgsz.pt", {"imgsz": [64, 64]}),
        "shape": models.save(models.CentredYolo(objectness=True), folder / "shape.pt",
                             {"shape": [1, 3, 96, 128], "stride": 32}),
        "names": models.save(models.CentredYolo(3, cup=0, chair=2), folder / "names.pt",
                             {"imgsz": 128, "names": names}),
        "random": models.save(models.seeded(models.TinyYolo), folder / "random.pt"),
        "bad_shape": models.save(models.BadShape(), folder / "bad_shape.pt"),
        "one_channel": models.save(models.NeedsOneChannel(), folder / "one_channel.pt"),
        "bad_metadata": models.save(models.CentredYolo(), folder / "bad_metadata.pt", "not json"),
    }


def detector(path: Path, **changes: object) -> TorchScriptDetector:
    return TorchScriptDetector(TorchScriptConfig(path, **changes))  # type: ignore[arg-type]


@pytest.mark.parametrize("layout", ["v8", "v5"])
def test_detections_decoded_suppressed_and_mapped_back(weights: dict[str, Path],
                                                       layout: str) -> None:
    found = detector(weights[layout], input_size=(128, 128)).detect(frame())
    # The shifted cup overlaps the cup by 15/17 and goes; the chair is another class and stays.
    assert [d.class_name for d in found] == ["chair", "cup"]
    chair, cup = found
    assert chair.score == pytest.approx(0.9)
    assert cup.score == pytest.approx(LETTERBOXED_MEAN, abs=1e-6)
    assert cup.box == pytest.approx(CUP_BOX) and chair.box == pytest.approx(CHAIR_BOX)
    assert cup.pixels == 8 * 4 and chair.pixels == 9 * 4
    assert cup.position is None and cup.instance_id == ""  # no depth readings in the frame


def test_the_threshold_is_on_the_final_score(weights: dict[str, Path]) -> None:
    dark = frame(40)  # letterboxed mean (96 * 40 + 32 * 114) / 32640 = 0.229 < 0.25
    assert [d.class_name for d in detector(weights["v8"], input_size=(128, 128)).detect(dark)] == [
        "chair"]
    assert [d.class_name for d in detector(weights["v8"], input_size=(128, 128),
                                           threshold=0.2).detect(dark)] == ["chair", "cup"]
    # YOLOv5: the cup's class score 0.9 times objectness 0.2 is 0.18; the chair 0.9 x 0.5.
    (chair,) = detector(weights["weak"], input_size=(64, 64)).detect(frame())
    assert chair.class_name == "chair" and chair.score == pytest.approx(0.45)


def test_iou_threshold_decides_what_is_suppressed(weights: dict[str, Path]) -> None:
    loose = detector(weights["v8"], input_size=(128, 128), iou_threshold=0.95).detect(frame())
    assert [d.class_name for d in loose] == ["chair", "cup", "cup"]
    assert loose[2].score == pytest.approx(LETTERBOXED_MEAN / 2, abs=1e-6)


def test_position_from_the_median_depth_of_the_box(weights: dict[str, Path]) -> None:
    chair, cup = detector(weights["v8"], input_size=(128, 128)).detect(
        frame(depth=measured_depth()))
    # Cup box: 32 pixels, 28 with readings (25 at 3 m, 3 at 9 m): median 3 m, centre (31.5, 23.5).
    assert cup.position == pytest.approx((0.0, 0.0, 3.0))
    # Chair box: one more column at 1 m; the median stays 3 m; centre u = 32.0.
    assert chair.position == pytest.approx(((32.0 - 31.5) * 3.0 / 50.0, 0.0, 3.0))


def test_input_size_from_the_export_metadata(weights: dict[str, Path]) -> None:
    ultralytics = detector(weights["imgsz"])
    assert ultralytics.input_size == (64, 64)
    _, cup = ultralytics.detect(frame())
    assert cup.box == pytest.approx((24.0, 20.0, 40.0, 28.0))  # scale 1, offset 8
    yolov5 = detector(weights["shape"])  # NCHW [1, 3, 96, 128]: width 128, height 96
    assert yolov5.input_size == (128, 96)
    _, cup = yolov5.detect(frame())
    assert cup.box == pytest.approx(CUP_BOX)
    assert cup.score == pytest.approx(GREY / 255, abs=1e-6)  # no padding at exactly scale 2
    assert detector(weights["imgsz"], input_size=(128, 128)).input_size == (128, 128)
    assert detector(weights["v8"]).input_size == (640, 640)


def test_class_names_from_the_export_metadata(weights: dict[str, Path]) -> None:
    found = detector(weights["names"]).detect(frame())
    # "Mug" is COCO's cup through the alias table; a class COCO lacks keeps its own name.
    assert [d.class_name for d in found] == ["door", "cup"]
    assert detector(weights["names"]).class_names == ("cup", "couch", "door")


def test_a_random_network_decodes_deterministically(weights: dict[str, Path]) -> None:
    rng = np.random.default_rng(11)
    rgb = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    scene = CameraFrame(0, K, rgb, rng.integers(0, 4000, (48, 64)).astype(np.uint16))
    first = detector(weights["random"], input_size=(64, 64), threshold=0.5)
    found = first.detect(scene)
    assert found == detector(weights["random"], input_size=(64, 64), threshold=0.5).detect(scene)
    assert found
    canvas = np.full((64, 64, 3), 114, np.uint8)
    canvas[8:56] = rgb
    raw = first.run(canvas)
    above = decode(raw.numpy(), 80, threshold=0.5)
    assert len(found) < len(above)  # suppression removed some
    for d in found:
        x1, y1, x2, y2 = d.box
        assert 0 <= x1 < x2 <= 64 and 0 <= y1 < y2 <= 48
        assert d.class_name in COCO_CLASSES and 0.5 <= d.score <= 1.0
        assert d.position is not None and d.pixels > 0


def test_decode_layouts_by_shape() -> None:
    rows = np.zeros((2, 84))
    rows[:, :4] = [[10, 10, 4, 4], [20, 20, 2, 2]]
    rows[0, 4 + 3] = 0.7
    rows[1, 4 + 9] = 0.6
    transposed = decode(rows.T[None], 80)
    assert transposed.layout is YoloLayout.YOLOV8
    assert transposed.boxes.tolist() == [[8, 8, 12, 12], [19, 19, 21, 21]]
    assert transposed.classes.tolist() == [3, 9]
    untransposed = decode(rows[None], 80)  # N x 84: YOLOv8 without the transpose
    assert untransposed.layout is YoloLayout.YOLOV8
    assert untransposed.scores.tolist() == pytest.approx([0.7, 0.6])
    with pytest.raises(PerceptionError, match="ambiguous"):
        decode(np.zeros((84, 85)), 80)
    with pytest.raises(PerceptionError, match="batch of 2"):
        decode(np.zeros((2, 84, 5)), 80)
    assert len(decode(np.zeros((1, 84, 0)), 80)) == 0


def test_an_explicit_layout_that_does_not_fit_is_an_error(weights: dict[str, Path]) -> None:
    with pytest.raises(PerceptionError, match=r"v8\.pt: output \(84, 3\) has 3 columns; YOLOv5"):
        detector(weights["v8"], input_size=(64, 64), layout=YoloLayout.YOLOV5).detect(frame())
    found = detector(weights["v5"], input_size=(128, 128), layout=YoloLayout.YOLOV5).detect(frame())
    assert [d.class_name for d in found] == ["chair", "cup"]


def test_errors_name_the_file(weights: dict[str, Path], tmp_path: Path) -> None:
    missing = tmp_path / "yolov8n.torchscript"
    with pytest.raises(PerceptionError,
                       match=f"{re.escape(str(missing))}: no such weights file.*nothing is downloaded"):
        detector(missing)
    with pytest.raises(PerceptionError, match="is a directory"):
        detector(tmp_path)
    state = tmp_path / "state.pt"
    torch.save(models.TinyYolo().state_dict(), state)
    with pytest.raises(PerceptionError, match=f"{re.escape(str(state))}: not a TorchScript file"):
        detector(state)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"\x00not a model")
    with pytest.raises(PerceptionError, match=f"{re.escape(str(junk))}: not a TorchScript file"):
        detector(junk)
    with pytest.raises(PerceptionError, match=r"bad_shape\.pt: output \(10, 7\) matches neither"):
        detector(weights["bad_shape"], input_size=(64, 64)).detect(frame())
    with pytest.raises(PerceptionError, match=r"fails on a 1 x 3 x 64 x 64 input: Given groups=1"):
        detector(weights["one_channel"], input_size=(64, 64)).detect(frame())
    with pytest.raises(PerceptionError, match=r"bad_metadata\.pt: config\.txt is not JSON"):
        detector(weights["bad_metadata"])
    with pytest.raises(PerceptionError, match=r"threshold 1\.5 is not within"):
        TorchScriptConfig(weights["v8"], threshold=1.5)
    mono = CameraFrame(0, K, np.zeros((48, 64), np.uint8), np.zeros((48, 64), np.uint16))
    with pytest.raises(PerceptionError, match=r"needs an RGB uint8 image"):
        detector(weights["v8"], input_size=(64, 64)).detect(mono)


def test_built_from_the_table_with_its_defaults_and_provenance(weights: dict[str, Path]) -> None:
    assert DETECTORS[DetectorKind.TORCHSCRIPT] is TorchScriptDetector
    built = build_detector(DetectorKind.TORCHSCRIPT, LearnedOptions(weights["imgsz"]))
    assert isinstance(built, TorchScriptDetector)
    assert built.kind is DetectorKind.TORCHSCRIPT and not built.needs_instances
    provenance = built.provenance()
    assert provenance["threshold"] == "0.25" and provenance["input_size"] == "64x64"
    assert provenance["weights_sha256"] == file_sha256(weights["imgsz"])
    assert provenance["torch"] == torch.__version__ and provenance["layout"] == "auto"
    assert json.loads(json.dumps(provenance)) == provenance
    assert torch.get_num_threads() == 1
    with pytest.raises(PerceptionError, match="oracle detector needs the simulator's instance"):
        build_detector(DetectorKind.ORACLE, LearnedOptions(weights["v8"]))
