"""Non-maximum suppression over (x1, y1, x2, y2) boxes, greedy, in numpy.

torchvision's ``nms`` is the reference: boxes are continuous coordinates (area without +1), a box
is suppressed by a higher-scoring kept box when their IoU is strictly greater than the threshold,
and equal scores keep input order (a stable sort), so the result never depends on the platform.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.intp]


def box_area(boxes: npt.ArrayLike) -> FloatArray:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.clip(b[:, 2] - b[:, 0], 0.0, None) * np.clip(b[:, 3] - b[:, 1], 0.0, None)


def box_iou(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """The IoU of every box of ``a`` with every box of ``b``: an (len(a), len(b)) matrix."""
    first = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    second = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    top_left = np.maximum(first[:, None, :2], second[None, :, :2])
    bottom_right = np.minimum(first[:, None, 2:], second[None, :, 2:])
    size = np.clip(bottom_right - top_left, 0.0, None)
    inter = size[..., 0] * size[..., 1]
    union = box_area(first)[:, None] + box_area(second)[None, :] - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        # Two empty boxes overlap nowhere: IoU 0, not NaN.
        return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def nms(boxes: npt.ArrayLike, scores: npt.ArrayLike, iou_threshold: float) -> IndexArray:
    """Indices of the boxes kept, highest score first."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if len(b) != len(s):
        raise ValueError(f"{len(b)} boxes but {len(s)} scores")
    order = np.argsort(-s, kind="stable")
    areas = box_area(b)
    keep: list[int] = []
    while order.size:
        best = int(order[0])
        keep.append(best)
        rest = order[1:]
        if not rest.size:
            break
        top_left = np.maximum(b[best, :2], b[rest, :2])
        bottom_right = np.minimum(b[best, 2:], b[rest, 2:])
        size = np.clip(bottom_right - top_left, 0.0, None)
        inter = size[:, 0] * size[:, 1]
        union = areas[best] + areas[rest] - inter
        iou = np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)
        order = rest[iou <= iou_threshold]
    return np.asarray(keep, dtype=np.intp)


def batched_nms(boxes: npt.ArrayLike, scores: npt.ArrayLike, classes: npt.ArrayLike,
                iou_threshold: float) -> IndexArray:
    """Class-wise NMS: boxes of different classes never suppress each other. Kept indices come
    highest score first (ties: input order), across classes."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    c = np.asarray(classes).reshape(-1)
    if not (len(b) == len(s) == len(c)):
        raise ValueError(f"{len(b)} boxes, {len(s)} scores and {len(c)} classes")
    kept: list[IndexArray] = []
    for label in np.unique(c):
        members = np.flatnonzero(c == label)
        kept.append(members[nms(b[members], s[members], iou_threshold)])
    if not kept:
        return np.zeros(0, dtype=np.intp)
    merged = np.concatenate(kept)
    # Order across classes as one greedy pass would: by score, ties by input index.
    return merged[np.lexsort((merged, -s[merged]))]
