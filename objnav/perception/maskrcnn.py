"""Mask R-CNN, the paper's detector, from a local file: a TorchScript export of torchvision's
model (torch.jit.script), or a state dict loaded into torchvision's ``maskrcnn_resnet50_fpn``
where torchvision imports. Never a download: the model is built with ``weights=None`` and
``weights_backbone=None`` and only the given file fills it.

Both give torchvision's output: per image a dict of ``boxes`` (x1 y1 x2 y2, image pixels),
``labels`` (torchvision's 91-index COCO category ids), ``scores`` and ``masks`` (N x 1 x H x W
probabilities); a scripted model returns it as ``(losses, detections)``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from objnav.coco import COCO_CLASSES
from objnav.detector_kinds import DetectorKind
from objnav.hashing import file_sha256
from objnav.messages.convert import Detection
from objnav.perception.detector import CameraFrame
from objnav.perception.errors import PerceptionError
from objnav.perception.learned import LearnedOptions, torch_version
from objnav.perception.regions import region_detection
from objnav.perception.torchscript import check_rgb, image_tensor
from objnav.perception.weights import (
    error_line,
    is_torchscript,
    load_torchscript,
    require_weights,
    use_one_thread,
)

# COCO's category ids run 1..90 with ten ids unused; torchvision's detection models keep that
# numbering (0 is the background), so their label ids index this table.
UNUSED_COCO_IDS = frozenset({12, 26, 29, 30, 45, 66, 68, 69, 71, 83})
NOT_A_CLASS = "N/A"
BACKGROUND = "__background__"


def _categories() -> tuple[str, ...]:
    names = iter(COCO_CLASSES)
    return (BACKGROUND, *(NOT_A_CLASS if i in UNUSED_COCO_IDS else next(names)
                          for i in range(1, 91)))


MASKRCNN_CATEGORIES: tuple[str, ...] = _categories()


def category_name(label: int) -> str | None:
    """The COCO name of a torchvision label id; None for the background and unused ids."""
    if not 0 < label < len(MASKRCNN_CATEGORIES):
        return None
    name = MASKRCNN_CATEGORIES[label]
    return None if name == NOT_A_CLASS else name


@dataclass(frozen=True)
class MaskRCNNConfig:
    weights: Path
    threshold: float = 0.5
    mask_threshold: float = 0.5  # a pixel belongs to the object above this mask probability

    def __post_init__(self) -> None:
        for name, value in (("threshold", self.threshold), ("mask threshold", self.mask_threshold)):
            if not 0.0 <= value <= 1.0:
                raise PerceptionError(f"{name} {value} is not within [0, 1]")


def _numpy(value: Any, name: str, origin: str) -> Any:
    import torch

    if not isinstance(value, torch.Tensor):
        raise PerceptionError(f"{origin}: output {name!r} is {type(value).__name__}, not a tensor")
    return value.detach().float().cpu().numpy()


def image_output(output: Any, origin: str) -> dict[str, Any]:
    """The one image's detection dict of a model's output, scripted or eager."""
    detections = output
    if (isinstance(output, tuple | list) and len(output) == 2 and isinstance(output[0], dict)
            and isinstance(output[1], list)):
        detections = output[1]  # scripted: (losses, detections)
    if (not isinstance(detections, list) or len(detections) != 1
            or not isinstance(detections[0], dict)):
        raise PerceptionError(f"{origin}: the model's output is not torchvision's detection "
                              "format (a list of one dict of boxes, labels, scores, masks per image)")
    found: dict[str, Any] = detections[0]
    missing = [key for key in ("boxes", "labels", "scores") if key not in found]
    if missing:
        raise PerceptionError(f"{origin}: the model's output has no {', '.join(missing)}")
    return found


def decode_detections(output: Any, frame: CameraFrame, threshold: float,
                      mask_threshold: float = 0.5, origin: str = "model") -> list[Detection]:
    """torchvision-format output as Detections: scores at least ``threshold``, labels that name
    a COCO class; with masks, pixels and depth from the mask's pixels above ``mask_threshold``."""
    found = image_output(output, origin)
    boxes = _numpy(found["boxes"], "boxes", origin).reshape(-1, 4)
    labels = _numpy(found["labels"], "labels", origin).reshape(-1).astype(np.int64)
    scores = _numpy(found["scores"], "scores", origin).reshape(-1)
    if not (len(boxes) == len(labels) == len(scores)):
        raise PerceptionError(f"{origin}: {len(boxes)} boxes, {len(labels)} labels and "
                              f"{len(scores)} scores")
    height, width = frame.rgb.shape[:2]
    masks = None
    if "masks" in found:
        masks = _numpy(found["masks"], "masks", origin)
        if masks.ndim == 4 and masks.shape[1] == 1:
            masks = masks[:, 0]
        if masks.shape != (len(boxes), height, width):
            raise PerceptionError(f"{origin}: masks of shape {masks.shape} for {len(boxes)} "
                                  f"boxes on a {width} x {height} image")
    detections = []
    for i in range(len(boxes)):
        name = category_name(int(labels[i]))
        if name is None or not scores[i] >= threshold:
            continue
        x1, x2 = (float(np.clip(boxes[i, j], 0.0, width)) for j in (0, 2))
        y1, y2 = (float(np.clip(boxes[i, j], 0.0, height)) for j in (1, 3))
        mask = masks[i] > mask_threshold if masks is not None else None
        detections.append(region_detection(name, float(scores[i]), (x1, y1, x2, y2), frame, mask))
    return detections


def load_state_dict_model(path: Path) -> Any:
    """torchvision's Mask R-CNN (ResNet-50 FPN, 91 classes) filled from the state dict at
    ``path``."""
    import torch

    try:
        detection = importlib.import_module("torchvision.models.detection")
    except Exception as err:  # a torchvision built for another torch fails with RuntimeError
        raise PerceptionError(f"{path}: a Mask R-CNN state dict needs torchvision, which does not "
                              f"import here ({error_line(err)}); export the model with "
                              "torch.jit.script and give that file instead") from None
    model = detection.maskrcnn_resnet50_fpn(weights=None, weights_backbone=None)
    try:
        state = torch.load(str(path), map_location="cpu", weights_only=True)
    except Exception as err:  # unpickling fails in many ways on a file that is no state dict
        raise PerceptionError(f"{path}: not a state dict torch.load can read: "
                              f"{error_line(err)}") from None
    if isinstance(state, dict) and isinstance(state.get("model"), dict):
        state = state["model"]  # a training checkpoint (torchvision's reference scripts)
    if not isinstance(state, dict):
        raise PerceptionError(f"{path}: holds {type(state).__name__}, not a state dict")
    try:
        model.load_state_dict(state)
    except RuntimeError as err:
        raise PerceptionError(f"{path}: does not fit maskrcnn_resnet50_fpn: "
                              f"{error_line(err)}") from None
    model.eval()
    return model


class MaskRCNNDetector:
    def __init__(self, config: MaskRCNNConfig) -> None:
        use_one_thread()
        self.config = config
        path = require_weights(config.weights, DetectorKind.MASKRCNN.value)
        if is_torchscript(path):
            self._module, _ = load_torchscript(path, DetectorKind.MASKRCNN.value)
            self.source = "torchscript"
        else:
            self._module = load_state_dict_model(path)
            self.source = "torchvision"

    @classmethod
    def from_options(cls, options: LearnedOptions) -> MaskRCNNDetector:
        if options.threshold is None:
            return cls(MaskRCNNConfig(options.weights))
        return cls(MaskRCNNConfig(options.weights, options.threshold))

    @property
    def kind(self) -> DetectorKind:
        return DetectorKind.MASKRCNN

    def provenance(self) -> dict[str, str]:
        config = self.config
        return {"detector": self.kind.value, "weights": str(config.weights),
                "weights_sha256": file_sha256(config.weights), "threshold": f"{config.threshold:g}",
                "mask_threshold": f"{config.mask_threshold:g}", "model": self.source,
                "torch": torch_version()}

    @property
    def needs_instances(self) -> bool:
        return False

    def detect(self, frame: CameraFrame) -> list[Detection]:
        import torch

        config = self.config
        check_rgb(frame, config.weights)
        try:
            with torch.inference_mode():
                output = self._module([image_tensor(frame.rgb)])
        except RuntimeError as err:
            height, width = frame.rgb.shape[:2]
            raise PerceptionError(f"{config.weights}: the model fails on a {width} x {height} "
                                  f"image: {error_line(err)}") from None
        return decode_detections(output, frame, config.threshold, config.mask_threshold,
                                 str(config.weights))
