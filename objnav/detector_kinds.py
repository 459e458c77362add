"""The choices perception offers (detector kinds, how an image fits a network's input, the output
layout of a YOLO-style network), in a module of their own so that the command line can list
them without importing what runs them."""

from __future__ import annotations

from enum import StrEnum


class DetectorKind(StrEnum):
    ORACLE = "oracle"
    TORCHSCRIPT = "torchscript"  # a YOLO-style network exported with torch.jit
    MASKRCNN = "maskrcnn"  # torchvision's Mask R-CNN (TorchScript export or state dict)


# The kinds that run on any colour image (the oracle reads the simulator's instance masks);
# objnav.perception.LEARNED builds each. Outside objnav.perception, whose package imports
# every detector (scipy, through the oracle).
LEARNED_DETECTORS: tuple[DetectorKind, ...] = (DetectorKind.TORCHSCRIPT, DetectorKind.MASKRCNN)


class Fit(StrEnum):
    LETTERBOX = "letterbox"
    STRETCH = "stretch"


class YoloLayout(StrEnum):
    AUTO = "auto"
    YOLOV5 = "yolov5"  # N x (4 box + objectness + C), one row per candidate
    YOLOV8 = "yolov8"  # (4 box + C) x N, one column per candidate
