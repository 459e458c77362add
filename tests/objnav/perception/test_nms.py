"""Non-maximum suppression on hand-computed cases, class-wise suppression, and the letterbox's
mapping to the network input and back."""

from __future__ import annotations

import numpy as np
import pytest

from objnav.detector_kinds import Fit
from objnav.perception.letterbox import PAD_VALUE, fit_image, place
from objnav.perception.nms import batched_nms, box_iou, nms

A = [0.0, 0.0, 10.0, 10.0]
B = [5.0, 0.0, 15.0, 10.0]  # IoU with A: 50 / 150 = 1/3
C = [1.0, 1.0, 11.0, 11.0]  # IoU with A: 81 / 119
D = [20.0, 20.0, 30.0, 30.0]  # overlaps nothing
BOXES = [A, B, C, D]
SCORES = [0.9, 0.8, 0.85, 0.1]


def test_iou_by_hand() -> None:
    iou = box_iou([A], [A, B, C, D, [0.0, 0.0, 5.0, 5.0]])
    assert iou.shape == (1, 5)
    assert iou[0] == pytest.approx([1.0, 1 / 3, 81 / 119, 0.0, 0.25])
    assert box_iou([[3.0, 3.0, 3.0, 3.0]], [[3.0, 3.0, 3.0, 3.0]])[0, 0] == 0.0  # empty: no NaN


def test_nms_keeps_the_best_and_suppresses_strictly_above_the_threshold() -> None:
    # A (0.9) suppresses C (0.68 > 0.5); B overlaps A by 1/3 only; D overlaps nothing.
    assert nms(BOXES, SCORES, 0.5).tolist() == [0, 1, 3]
    assert nms(BOXES, SCORES, 0.3).tolist() == [0, 3]
    assert nms(BOXES, SCORES, 1 / 3).tolist() == [0, 1, 3]  # IoU equal to the threshold stays
    assert nms(BOXES, SCORES, 0.9).tolist() == [0, 2, 1, 3]  # best first


def test_only_kept_boxes_suppress() -> None:
    # X suppresses Y (60/140); Y would suppress Z (60/140) but is gone; X and Z overlap 20/180.
    boxes = [[0.0, 0.0, 10.0, 10.0], [4.0, 0.0, 14.0, 10.0], [8.0, 0.0, 18.0, 10.0]]
    assert nms(boxes, [0.9, 0.8, 0.7], 0.4).tolist() == [0, 2]


def test_equal_scores_keep_input_order_and_empty_input() -> None:
    assert nms([A, A, A], [0.5, 0.5, 0.5], 0.5).tolist() == [0]
    assert nms([D, A], [0.5, 0.5], 0.5).tolist() == [0, 1]
    assert nms(np.zeros((0, 4)), np.zeros(0), 0.5).tolist() == []
    assert batched_nms(np.zeros((0, 4)), np.zeros(0), np.zeros(0, int), 0.5).tolist() == []
    with pytest.raises(ValueError, match="2 boxes but 1 scores"):
        nms([A, B], [0.5], 0.5)


def test_classes_do_not_suppress_each_other() -> None:
    # C is another class than A: kept, and the result is ordered by score across classes.
    assert batched_nms(BOXES, SCORES, [0, 0, 1, 0], 0.5).tolist() == [0, 2, 1, 3]
    # Same classes: as plain NMS.
    assert batched_nms(BOXES, SCORES, [3, 3, 3, 3], 0.5).tolist() == nms(BOXES, SCORES, 0.5).tolist()
    # Each class on its own: B and C both go when they share A's class at 0.3.
    assert batched_nms(BOXES, SCORES, [7, 7, 7, 2], 0.3).tolist() == [0, 3]


def _greedy(boxes: np.ndarray, scores: np.ndarray, threshold: float) -> list[int]:
    """The textbook loop, one pair at a time."""
    order = sorted(range(len(scores)), key=lambda i: (-scores[i], i))
    keep: list[int] = []
    for i in order:
        if all(box_iou([boxes[i]], [boxes[k]])[0, 0] <= threshold for k in keep):
            keep.append(i)
    return keep


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nms_matches_the_textbook_loop_on_random_boxes(seed: int) -> None:
    rng = np.random.default_rng(seed)
    corners = rng.uniform(0, 100, (200, 2))
    boxes = np.column_stack([corners, corners + rng.uniform(5, 40, (200, 2))])
    scores = rng.uniform(0, 1, 200)
    classes = rng.integers(0, 3, 200)
    assert nms(boxes, scores, 0.45).tolist() == _greedy(boxes, scores, 0.45)
    expected = sorted((i for c in range(3)
                       for i in np.flatnonzero(classes == c)[_greedy(boxes[classes == c],
                                                                     scores[classes == c], 0.45)]),
                      key=lambda i: (-scores[i], i))
    assert batched_nms(boxes, scores, classes, 0.45).tolist() == expected


def test_letterbox_mapping_by_hand() -> None:
    # 64 x 48 into 128 x 128: scale 2, 96 rows high, 16 rows of padding above and below.
    placement = place((64, 48), (128, 128))
    assert (placement.scale_x, placement.scale_y) == (2.0, 2.0)
    assert (placement.offset_x, placement.offset_y) == (0, 16)
    assert placement.to_input([[10, 10, 20, 20]]).tolist() == [[20, 36, 40, 56]]
    assert placement.to_image([[20, 36, 40, 56]]).tolist() == [[10, 10, 20, 20]]
    # A box reaching into the padding is clipped to the image.
    assert placement.to_image([[-8, 0, 140, 20]]).tolist() == [[0, 0, 64, 2]]
    # Wide image: 100 x 50 into 64 x 64 at scale 0.64, padded above and below.
    wide = place((100, 50), (64, 64))
    assert (wide.scale_x, wide.scale_y, wide.offset_x, wide.offset_y) == (0.64, 0.64, 0, 16)


def test_letterbox_inverse_is_exact_after_rounding() -> None:
    # 33 x 17 into 64: 64 x 33 after rounding, so the y scale is 33/17, not 64/33.
    placement = place((33, 17), (64, 64))
    assert (placement.scale_x, placement.scale_y) == (64 / 33, 33 / 17)
    assert placement.offset_y == (64 - 33) // 2
    boxes = np.array([[1.5, 2.0, 30.0, 16.0], [0.0, 0.0, 33.0, 17.0]])
    assert placement.to_image(placement.to_input(boxes)) == pytest.approx(boxes, abs=1e-12)
    assert placement.to_input([[0.0, 0.0, 33.0, 17.0]])[0] == pytest.approx([0.0, 15.0, 64.0, 48.0])


def test_stretch_scales_each_axis() -> None:
    placement = place((64, 48), (128, 128), Fit.STRETCH)
    assert (placement.scale_x, placement.scale_y, placement.offset_x, placement.offset_y) == (
        2.0, 128 / 48, 0, 0)
    assert placement.to_image([[0, 0, 128, 128]]).tolist() == [[0, 0, 64, 48]]


def test_fitted_image_holds_the_image_between_grey_bands() -> None:
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    canvas, placement = fit_image(image, (64, 64))  # no scaling: 8 grey rows above and below
    assert canvas.shape == (64, 64, 3) and placement.offset_y == 8
    assert np.array_equal(canvas[8:56], image)
    assert (canvas[:8] == PAD_VALUE).all() and (canvas[56:] == PAD_VALUE).all()
    doubled, _ = fit_image(np.full((48, 64, 3), 200, np.uint8), (128, 128))
    assert (doubled[16:112] == 200).all() and (doubled[:16] == PAD_VALUE).all()
    assert (doubled[112:] == PAD_VALUE).all()
