"""The oracle detector: detections read off the simulator's instance mask.

It sees what the camera sees, exactly — unless asked to err like a learned detector: misses,
box jitter and class confusions (the paper reports laptops taken for TVs), all seeded.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from objnav.detector_kinds import DetectorKind
from objnav.messages.convert import Detection
from objnav.perception.detector import CameraFrame
from objnav.perception.errors import PerceptionError


@dataclass(frozen=True)
class OracleConfig:
    min_pixels: int = 30
    max_range_m: float = 6.0
    miss_rate: float = 0.0
    box_jitter_px: float = 0.0
    confusion_rate: float = 0.0
    confusions: Mapping[str, str] = field(default_factory=lambda: {"laptop": "tv"})


class OracleDetector:
    def __init__(self, instance_classes: Mapping[int, str], config: OracleConfig | None = None,
                 seed: int = 0) -> None:
        self._classes = dict(sorted(instance_classes.items()))
        self.config = config or OracleConfig()
        self._rng = np.random.default_rng(seed)
        self._coordinates: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    def _pixel_coordinates(self, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        cached = self._coordinates.get(shape)
        if cached is None:
            rows, cols = np.indices(shape)
            cached = (rows.reshape(-1).astype(np.float64), cols.reshape(-1).astype(np.float64))
            self._coordinates[shape] = cached
        return cached

    @property
    def kind(self) -> DetectorKind:
        return DetectorKind.ORACLE

    @property
    def needs_instances(self) -> bool:
        return True

    def detect(self, frame: CameraFrame) -> list[Detection]:
        if frame.instances is None:
            raise PerceptionError("the oracle detector needs /camera/instances (simulation only)")
        config = self.config
        instances = frame.instances
        flat = instances.reshape(-1)
        foreground = np.flatnonzero(flat)  # statistics over object pixels only
        labels = flat[foreground].astype(np.intp)
        counts = np.bincount(labels)
        present = [int(i) for i in np.nonzero(counts >= config.min_pixels)[0]
                   if i != 0 and int(i) in self._classes]
        if not present:
            return []
        size = len(counts)
        depth = frame.depth_mm.reshape(-1)[foreground].astype(np.float64)
        depth_counts = np.bincount(labels, weights=depth > 0, minlength=size)
        depth_sums = np.bincount(labels, weights=depth, minlength=size)
        rows, cols = self._pixel_coordinates(instances.shape)
        row_sums = np.bincount(labels, weights=rows[foreground], minlength=size)
        col_sums = np.bincount(labels, weights=cols[foreground], minlength=size)
        boxes = ndimage.find_objects(instances)
        medians = [depth_sums[i] / depth_counts[i] if depth_counts[i] else 0.0 for i in present]
        centres = [(row_sums[i] / counts[i], col_sums[i] / counts[i]) for i in present]
        k = frame.intrinsics
        detections = []
        for instance_id, median, (v, u) in zip(present, medians, centres, strict=True):
            if depth_counts[instance_id] == 0:
                continue
            z = float(median) / 1000.0  # mean depth of the visible pixels that have one
            if z > config.max_range_m:
                continue
            if config.miss_rate and self._rng.random() < config.miss_rate:
                continue
            name = self._classes[instance_id]
            if (config.confusion_rate and name in config.confusions
                    and self._rng.random() < config.confusion_rate):
                name = config.confusions[name]
            rows, cols = boxes[instance_id - 1]
            box = (float(cols.start), float(rows.start), float(cols.stop), float(rows.stop))
            if config.box_jitter_px:
                jitter = self._rng.normal(0.0, config.box_jitter_px, 4)
                x1, y1 = box[0] + jitter[0], box[1] + jitter[1]
                box = (x1, y1, max(x1 + 1, box[2] + jitter[2]), max(y1 + 1, box[3] + jitter[3]))
            position = ((float(u) - k.cx) * z / k.fx, (float(v) - k.cy) * z / k.fy, z)
            detections.append(Detection(name, 1.0, box, str(instance_id), position,
                                        int(counts[instance_id])))
        return detections
