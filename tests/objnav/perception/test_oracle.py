from __future__ import annotations

import numpy as np
import pytest

from objnav.messages.convert import Intrinsics
from objnav.perception import CameraFrame, OracleConfig, OracleDetector
from objnav.perception.errors import PerceptionError

K = Intrinsics(64, 48, 50.0, 50.0, 31.5, 23.5)


def frame(instances: np.ndarray, depth_mm: int = 2000) -> CameraFrame:
    depth = np.full(instances.shape, depth_mm, dtype=np.uint16)
    return CameraFrame(0, K, np.zeros((*instances.shape, 3), np.uint8), depth, instances)


def scene_mask() -> np.ndarray:
    mask = np.zeros((48, 64), dtype=np.uint16)
    mask[10:20, 5:25] = 1  # 200 px laptop
    mask[30:33, 40:43] = 2  # 9 px mouse: below the minimum size
    return mask


def test_boxes_pixels_and_positions() -> None:
    detector = OracleDetector({1: "laptop", 2: "mouse"}, OracleConfig(min_pixels=30))
    (laptop,) = detector.detect(frame(scene_mask()))
    assert laptop.class_name == "laptop" and laptop.box == (5.0, 10.0, 25.0, 20.0)
    assert laptop.pixels == 200 and laptop.instance_id == "1"
    assert laptop.position == pytest.approx(((14.5 - 31.5) * 2 / 50, (14.5 - 23.5) * 2 / 50, 2.0))


def test_range_limit() -> None:
    detector = OracleDetector({1: "laptop"}, OracleConfig(max_range_m=1.5))
    assert detector.detect(frame(scene_mask(), depth_mm=2000)) == []
    assert len(detector.detect(frame(scene_mask(), depth_mm=1000))) == 1


def test_noise_is_seeded_and_confuses_laptops_with_tvs() -> None:
    config = OracleConfig(miss_rate=0.3, box_jitter_px=1.5, confusion_rate=0.5)
    runs = []
    for seed in (7, 7, 8):
        detector = OracleDetector({1: "laptop"}, config, seed=seed)
        runs.append([detector.detect(frame(scene_mask())) for _ in range(40)])
    assert runs[0] == runs[1] and runs[0] != runs[2]
    found = [d for per_frame in runs[0] for d in per_frame]
    assert 15 < len(found) < 40  # some misses
    assert {d.class_name for d in found} == {"laptop", "tv"}


def test_oracle_needs_instances() -> None:
    no_mask = CameraFrame(0, K, np.zeros((48, 64, 3), np.uint8), np.zeros((48, 64), np.uint16))
    with pytest.raises(PerceptionError, match="instances"):
        OracleDetector({}).detect(no_mask)
