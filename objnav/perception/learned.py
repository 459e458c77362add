"""Building a learned detector from the options the command line gives every one of them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from objnav.detector_kinds import Fit, YoloLayout
from objnav.perception.detector import Detector


@dataclass(frozen=True)
class LearnedOptions:
    weights: Path
    threshold: float | None = None  # None: the detector's own default
    iou_threshold: float = 0.45  # TorchScript (YOLO) only: Mask R-CNN suppresses inside the model
    input_size: tuple[int, int] | None = None  # TorchScript only: (width, height)
    layout: YoloLayout = YoloLayout.AUTO  # TorchScript only
    fit: Fit = Fit.LETTERBOX  # TorchScript only


class LearnedDetector(Detector, Protocol):
    def provenance(self) -> dict[str, str]:
        """What a log needs to say about the detector that made its detections."""
        ...


def torch_version() -> str:
    import torch

    return str(torch.__version__)
