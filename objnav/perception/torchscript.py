"""The TorchScript detector: a YOLO-style network exported with torch.jit, run on the CPU.

The input size and class names come, in that order, from the configuration, from the
``config.txt`` extra file YOLOv5's and Ultralytics' exports write (``imgsz`` or ``shape``,
``names``), or default to 640 x 640 and the 80 COCO classes. The image is letterboxed to the
input, fed as RGB floats in [0, 1] (N x 3 x H x W), and the outputs decoded, suppressed class by
class and mapped back to image pixels.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from objnav.coco import COCO_CLASSES
from objnav.detector_kinds import DetectorKind, Fit, YoloLayout
from objnav.hashing import file_sha256
from objnav.messages.convert import Detection
from objnav.perception.detector import CameraFrame
from objnav.perception.errors import PerceptionError
from objnav.perception.learned import LearnedOptions, torch_version
from objnav.perception.letterbox import fit_image
from objnav.perception.regions import region_detection
from objnav.perception.weights import (
    METADATA_FILE,
    error_line,
    load_torchscript,
    use_one_thread,
)
from objnav.perception.yolo import decode, suppress
from objnav.semantic.names import normalise

DEFAULT_INPUT_SIZE = 640


@dataclass(frozen=True)
class TorchScriptConfig:
    weights: Path
    threshold: float = 0.25  # YOLOv5's and Ultralytics' default confidence
    iou_threshold: float = 0.45
    input_size: tuple[int, int] | None = None  # (width, height); None: the file's, else 640
    layout: YoloLayout = YoloLayout.AUTO
    fit: Fit = Fit.LETTERBOX
    max_detections: int = 300

    def __post_init__(self) -> None:
        if not 0.0 <= self.threshold <= 1.0:
            raise PerceptionError(f"threshold {self.threshold} is not within [0, 1]")
        if not 0.0 <= self.iou_threshold <= 1.0:
            raise PerceptionError(f"IoU threshold {self.iou_threshold} is not within [0, 1]")
        if self.input_size is not None and min(self.input_size) <= 0:
            raise PerceptionError(f"input size {self.input_size} must be positive")
        if self.max_detections <= 0:
            raise PerceptionError(f"max detections {self.max_detections} must be positive")


@dataclass(frozen=True)
class ExportMetadata:
    """What an export's ``config.txt`` says: input size (width, height) and class names."""

    input_size: tuple[int, int] | None = None
    names: tuple[str, ...] | None = None

    @classmethod
    def parse(cls, data: bytes | None, origin: Path) -> ExportMetadata:
        if not data:
            return cls()
        try:
            record = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise PerceptionError(f"{origin}: {METADATA_FILE} is not JSON: {err}") from None
        if not isinstance(record, dict):
            raise PerceptionError(f"{origin}: {METADATA_FILE} is not a JSON object")
        return cls(_input_size(record, origin), _names(record.get("names"), origin))


def _input_size(record: dict[str, Any], origin: Path) -> tuple[int, int] | None:
    # Ultralytics writes imgsz as [height, width] (or one int); YOLOv5 the input shape NCHW.
    value = record.get("imgsz")
    if value is None and isinstance(record.get("shape"), list) and len(record["shape"]) == 4:
        value = record["shape"][2:]
    if value is None:
        return None
    try:
        if isinstance(value, int | float):
            side = int(value)
            size = (side, side)
        else:
            height, width = (int(v) for v in value)
            size = (width, height)
    except (TypeError, ValueError):
        raise PerceptionError(f"{origin}: {METADATA_FILE} input size {value!r} is not "
                              "[height, width]") from None
    if min(size) <= 0:
        raise PerceptionError(f"{origin}: {METADATA_FILE} input size {value!r} is not positive")
    return size


def _names(value: Any, origin: Path) -> tuple[str, ...] | None:
    if value is None:
        return None
    if isinstance(value, dict):  # {"0": "person", ...}: JSON keys are strings
        try:
            indexed = {int(k): str(v) for k, v in value.items()}
        except ValueError:
            raise PerceptionError(f"{origin}: {METADATA_FILE} names have non-integer keys") from None
        if sorted(indexed) != list(range(len(indexed))):
            raise PerceptionError(f"{origin}: {METADATA_FILE} names are not numbered 0..n-1")
        raw = [indexed[i] for i in range(len(indexed))]
    elif isinstance(value, list):
        raw = [str(v) for v in value]
    else:
        raise PerceptionError(f"{origin}: {METADATA_FILE} names are neither a list nor a mapping")
    # COCO spellings where the alias table knows one; a custom model's own classes stay as named.
    return tuple(normalise(name) or name for name in raw)


def first_tensor(output: Any, origin: Path) -> Any:
    """The prediction tensor of a model's output: the tensor, or the first item of a tuple or
    list (YOLOv5 exports return (predictions, feature maps))."""
    import torch

    if isinstance(output, torch.Tensor):
        return output
    if isinstance(output, tuple | list) and output and isinstance(output[0], torch.Tensor):
        return output[0]
    raise PerceptionError(f"{origin}: the model returned {type(output).__name__}, not a tensor "
                          "of YOLO-style predictions")


def image_tensor(rgb: npt.NDArray[np.uint8]) -> Any:
    """H x W x 3 uint8 to a 3 x H x W float tensor in [0, 1]."""
    import torch

    # Decoded log images are read-only views of the message buffer; torch wants writable memory.
    pixels = np.require(rgb, requirements=["C_CONTIGUOUS", "WRITEABLE"])
    return torch.from_numpy(pixels).permute(2, 0, 1).float().div(255.0)


def check_rgb(frame: CameraFrame, origin: Path) -> None:
    if frame.rgb.ndim != 3 or frame.rgb.shape[2] != 3 or frame.rgb.dtype != np.uint8:
        raise PerceptionError(f"{origin}: needs an RGB uint8 image (H x W x 3), got "
                              f"{frame.rgb.shape} {frame.rgb.dtype}")


class TorchScriptDetector:
    def __init__(self, config: TorchScriptConfig) -> None:
        use_one_thread()
        self.config = config
        self._module, extras = load_torchscript(config.weights, DetectorKind.TORCHSCRIPT.value,
                                                (METADATA_FILE,))
        self.metadata = ExportMetadata.parse(extras.get(METADATA_FILE), config.weights)
        self.input_size: tuple[int, int] = (config.input_size or self.metadata.input_size
                                            or (DEFAULT_INPUT_SIZE, DEFAULT_INPUT_SIZE))
        self.class_names: tuple[str, ...] = self.metadata.names or COCO_CLASSES

    @classmethod
    def from_options(cls, options: LearnedOptions) -> TorchScriptDetector:
        defaults = TorchScriptConfig(options.weights)
        return cls(TorchScriptConfig(
            options.weights,
            defaults.threshold if options.threshold is None else options.threshold,
            options.iou_threshold, options.input_size, options.layout, options.fit))

    @property
    def kind(self) -> DetectorKind:
        return DetectorKind.TORCHSCRIPT

    @property
    def needs_instances(self) -> bool:
        return False

    def provenance(self) -> dict[str, str]:
        config = self.config
        width, height = self.input_size
        return {"detector": self.kind.value, "weights": str(config.weights),
                "weights_sha256": file_sha256(config.weights), "threshold": f"{config.threshold:g}",
                "iou_threshold": f"{config.iou_threshold:g}", "input_size": f"{width}x{height}",
                "layout": config.layout.value, "fit": config.fit.value,
                "classes": str(len(self.class_names)), "torch": torch_version()}

    def run(self, canvas: npt.NDArray[np.uint8]) -> Any:
        """The model's raw output for one image already fitted to the input size."""
        import torch

        try:
            with torch.inference_mode():
                return self._module(image_tensor(canvas).unsqueeze(0))
        except RuntimeError as err:
            width, height = self.input_size
            raise PerceptionError(f"{self.config.weights}: the model fails on a 1 x 3 x {height} "
                                  f"x {width} input: {error_line(err)}") from None

    def detect(self, frame: CameraFrame) -> list[Detection]:
        config = self.config
        check_rgb(frame, config.weights)
        canvas, placement = fit_image(frame.rgb, self.input_size, config.fit)
        output = first_tensor(self.run(canvas), config.weights)
        candidates = decode(output.detach().float().cpu().numpy(), len(self.class_names),
                            config.layout, config.threshold, str(config.weights))
        kept = suppress(candidates, config.iou_threshold, config.max_detections)
        detections = []
        for box, score, label in zip(placement.to_image(kept.boxes), kept.scores, kept.classes,
                                     strict=True):
            if box[2] <= box[0] or box[3] <= box[1]:
                continue  # wholly in the padding: nothing of it is in the image
            x1, y1, x2, y2 = (float(v) for v in box)
            detections.append(region_detection(self.class_names[int(label)], float(score),
                                                (x1, y1, x2, y2), frame))
        return detections
