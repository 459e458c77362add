"""Mask R-CNN: torchvision's output format decoded (91-index labels to COCO names, scores,
masks thresholded at 0.5), from a tiny TorchScript module built in the test; the state-dict
path's errors where torchvision is missing."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest
import torch

from objnav.coco import COCO_CLASSES
from objnav.messages.convert import Intrinsics
from objnav.perception import (
    DETECTORS,
    CameraFrame,
    DetectorKind,
    LearnedOptions,
    MaskRCNNConfig,
    MaskRCNNDetector,
    build_detector,
)
from objnav.perception.errors import PerceptionError
from objnav.perception.maskrcnn import MASKRCNN_CATEGORIES, category_name, decode_detections
from objnav.perception.torchscript import image_tensor
from tests.objnav.perception import models

K = Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)


def frame(value: int = 153, depth: np.ndarray | None = None) -> CameraFrame:
    rgb = np.full((48, 64, 3), value, np.uint8)
    return CameraFrame(0, K, rgb, np.zeros((48, 64), np.uint16) if depth is None else depth)


@pytest.fixture(scope="module")
def weights(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return models.save(models.seeded(models.TinyMaskRCNN),
                       tmp_path_factory.mktemp("maskrcnn") / "maskrcnn.pt")


def test_torchvision_category_ids() -> None:
    assert len(MASKRCNN_CATEGORIES) == 91
    named = [n for n in MASKRCNN_CATEGORIES if n not in ("__background__", "N/A")]
    assert tuple(named) == COCO_CLASSES
    spots = {1: "person", 11: "fire hydrant", 13: "stop sign", 44: "bottle", 46: "wine glass",
             47: "cup", 62: "chair", 67: "dining table", 70: "toilet", 72: "tv", 84: "book",
             90: "toothbrush"}
    assert {i: category_name(i) for i in spots} == spots
    assert [category_name(i) for i in (0, 12, 26, 83, 91, -1)] == [None] * 6


def test_detections_from_the_scripted_model(weights: Path) -> None:
    depth = np.full((48, 64), 500, np.uint16)
    depth[8:16, 6:18] = 2000  # the cup's mask; the rest of its box is at 0.5 m
    detector = MaskRCNNDetector(MaskRCNNConfig(weights))
    assert detector.source == "torchscript"
    cup, chair = detector.detect(frame(depth=depth))  # the unused id 12 and the 0.3 tv are out
    assert cup.class_name == "cup" and cup.score == pytest.approx(0.6, abs=1e-6)
    assert cup.box == (4.0, 6.0, 20.0, 18.0)
    assert cup.pixels == 8 * 12  # the 0.8 pixels; the 0.4 ring around them is not the cup
    # The mask's median depth (the box's would be 1.25 m) at the mask's centroid (11.5, 11.5).
    assert cup.position == pytest.approx(((11.5 - 31.5) * 2 / 50, (11.5 - 23.5) * 2 / 50, 2.0))
    # The chair's mask is a random convolution of the image: its pixels are those above 0.5.
    _, outputs = models.script(models.seeded(models.TinyMaskRCNN))([image_tensor(frame().rgb)])
    expected = int((outputs[0]["masks"][1, 0] > 0.5).sum())
    assert chair.class_name == "chair" and chair.pixels == expected and 0 < expected < 48 * 64


def test_threshold(weights: Path) -> None:
    assert [d.class_name for d in MaskRCNNDetector(MaskRCNNConfig(weights)).detect(frame(100))] == [
        "chair"]  # the cup scores the mean, 100 / 255 < 0.5
    low = MaskRCNNDetector(MaskRCNNConfig(weights, threshold=0.2)).detect(frame())
    assert [d.class_name for d in low] == ["cup", "chair", "tv"]
    tv = low[2]  # its mask is empty: pixels and depth come from the box
    assert tv.pixels == 50 * 20 and tv.position is None


def test_decoding_the_eager_format_and_boxes_without_masks() -> None:
    eager = [{"boxes": torch.tensor([[-3.0, 2.0, 70.0, 10.0]]), "labels": torch.tensor([64]),
              "scores": torch.tensor([0.8]), "masks": torch.ones(1, 48, 64)}]
    (plant,) = decode_detections(eager, frame(), 0.5)
    assert plant.class_name == "potted plant" and plant.box == (0.0, 2.0, 64.0, 10.0)  # clipped
    assert plant.pixels == 48 * 64  # masks without the channel axis
    depth = np.full((48, 64), 1500, np.uint16)
    faster = [{"boxes": torch.tensor([[10.0, 10.0, 20.0, 14.0]]), "labels": torch.tensor([1]),
               "scores": torch.tensor([0.7])}]
    (person,) = decode_detections(faster, frame(depth=depth), 0.5)
    assert person.pixels == 40 and person.position is not None and person.position[2] == 1.5


def test_output_format_errors() -> None:
    with pytest.raises(PerceptionError, match=r"m\.pt: the model's output is not torchvision's"):
        decode_detections(torch.zeros(1, 84, 3), frame(), 0.5, origin="m.pt")
    with pytest.raises(PerceptionError, match="has no labels, scores"):
        decode_detections([{"boxes": torch.zeros(0, 4)}], frame(), 0.5)
    wrong = [{"boxes": torch.zeros(1, 4), "labels": torch.tensor([1]), "scores": torch.ones(1),
              "masks": torch.zeros(1, 1, 24, 32)}]
    with pytest.raises(PerceptionError, match=r"masks of shape \(1, 24, 32\) for 1 boxes on a 64 x 48"):
        decode_detections(wrong, frame(), 0.5)


def test_a_state_dict_is_a_one_line_error_naming_the_file(tmp_path: Path) -> None:
    state = tmp_path / "maskrcnn_resnet50_fpn_coco.pth"
    torch.save(models.TinyMaskRCNN().state_dict(), state)
    # Without torchvision (as beside torch 2.13 here) the state dict cannot be used; with it,
    # this one does not fit torchvision's model. Neither downloads anything.
    expected = ("does not fit maskrcnn_resnet50_fpn" if importlib.util.find_spec("torchvision")
                else "a Mask R-CNN state dict needs torchvision, which does not import here")
    with pytest.raises(PerceptionError, match=f"{re.escape(str(state))}: {expected}") as caught:
        MaskRCNNDetector(MaskRCNNConfig(state))
    assert "\n" not in str(caught.value)


def test_missing_weights_and_the_table(tmp_path: Path, weights: Path) -> None:
    missing = tmp_path / "mask_rcnn_coco.pt"
    with pytest.raises(PerceptionError, match=f"{re.escape(str(missing))}: no such weights file"):
        MaskRCNNDetector(MaskRCNNConfig(missing))
    assert DETECTORS[DetectorKind.MASKRCNN] is MaskRCNNDetector
    built = build_detector(DetectorKind.MASKRCNN, LearnedOptions(weights, threshold=0.7))
    assert isinstance(built, MaskRCNNDetector) and built.config.threshold == 0.7
    provenance = built.provenance()
    assert provenance["detector"] == "maskrcnn" and provenance["model"] == "torchscript"
    assert build_detector(DetectorKind.MASKRCNN, LearnedOptions(weights)).config.threshold == 0.5
