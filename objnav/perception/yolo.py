"""YOLO-style detector outputs: rows of (cx, cy, w, h, [objectness], class scores).

Two layouts are common in TorchScript exports: YOLOv5's ``N x (5 + C)`` with an objectness
column (a box's class score is objectness times class probability), and YOLOv8's transposed
``(4 + C) x N`` without one. Columns past the class scores (segmentation models' mask
coefficients) are ignored. Box coordinates are network-input pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from objnav.detector_kinds import YoloLayout
from objnav.perception.errors import PerceptionError
from objnav.perception.nms import batched_nms


@dataclass(frozen=True)
class Candidates:
    """Boxes (x1, y1, x2, y2, input pixels), best class and its score, one row per box."""

    boxes: npt.NDArray[np.float64]
    scores: npt.NDArray[np.float64]
    classes: npt.NDArray[np.intp]
    layout: YoloLayout

    def __len__(self) -> int:
        return len(self.scores)

    def select(self, keep: npt.NDArray[np.intp]) -> Candidates:
        return Candidates(self.boxes[keep], self.scores[keep], self.classes[keep], self.layout)


def _rows(output: npt.NDArray[np.float64], layout: YoloLayout, num_classes: int,
          origin: str) -> tuple[npt.NDArray[np.float64], YoloLayout]:
    """The output as one row per candidate, with the layout it was read in."""
    shape = output.shape
    v5, v8 = 5 + num_classes, 4 + num_classes
    if layout is YoloLayout.YOLOV5:
        if shape[1] < v5:
            raise PerceptionError(f"{origin}: output {tuple(shape)} has {shape[1]} columns; "
                                  f"YOLOv5 needs 5 + {num_classes} classes = {v5}")
        return output, layout
    if layout is YoloLayout.YOLOV8:
        if shape[0] < v8:
            raise PerceptionError(f"{origin}: output {tuple(shape)} has {shape[0]} rows; "
                                  f"YOLOv8 needs 4 + {num_classes} classes = {v8}")
        return output.T, layout
    matches = []
    if shape[1] == v5:
        matches.append((output, YoloLayout.YOLOV5))
    if shape[0] == v8:
        matches.append((output.T, YoloLayout.YOLOV8))
    if shape[1] == v8:  # YOLOv8 exported without the transpose
        matches.append((output, YoloLayout.YOLOV8))
    if len(matches) == 1:
        return matches[0]
    why = "is ambiguous" if matches else "matches neither"
    raise PerceptionError(f"{origin}: output {tuple(shape)} {why} YOLOv5 (N x {v5}) and YOLOv8 "
                          f"({v8} x N) for {num_classes} classes; give --layout")


def decode(output: npt.ArrayLike, num_classes: int, layout: YoloLayout = YoloLayout.AUTO,
           threshold: float = 0.25, origin: str = "model") -> Candidates:
    """The candidates scoring at least ``threshold``, before suppression."""
    array = np.asarray(output, dtype=np.float64)
    if array.ndim == 3:
        if array.shape[0] != 1:
            raise PerceptionError(f"{origin}: output {array.shape} holds a batch of "
                                  f"{array.shape[0]}; one image was given")
        array = array[0]
    if array.ndim != 2:
        raise PerceptionError(f"{origin}: output of shape {array.shape} is not YOLO-style "
                              "(N x (5 + C) or (4 + C) x N)")
    rows, resolved = _rows(array, layout, num_classes, origin)
    if resolved is YoloLayout.YOLOV5:
        class_scores = rows[:, 4:5] * rows[:, 5:5 + num_classes]
    else:
        class_scores = rows[:, 4:4 + num_classes]
    if not len(rows):
        return Candidates(np.zeros((0, 4)), np.zeros(0), np.zeros(0, dtype=np.intp), resolved)
    classes = np.argmax(class_scores, axis=1).astype(np.intp)  # ties: the lower class id
    scores = class_scores[np.arange(len(rows)), classes]
    keep = np.flatnonzero(scores >= threshold)
    cx, cy, w, h = (rows[keep, i] for i in range(4))
    boxes = np.column_stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]).reshape(-1, 4)
    return Candidates(boxes, scores[keep], classes[keep], resolved)


def suppress(candidates: Candidates, iou_threshold: float, max_detections: int) -> Candidates:
    """Class-wise non-maximum suppression; at most ``max_detections``, best first."""
    keep = batched_nms(candidates.boxes, candidates.scores, candidates.classes, iou_threshold)
    return candidates.select(keep[:max_detections])
