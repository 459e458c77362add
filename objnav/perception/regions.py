"""A learned detector's box or mask as a Detection: pixel count and, where depth has readings in
the region, the object's centre in the camera's optical frame.

The oracle knows exactly which pixels show an object; a box also holds background, so the depth
taken is the median over the region's valid readings (robust to the background a box corner
catches), not the mean.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from objnav.messages.convert import Detection
from objnav.perception.detector import CameraFrame


def box_pixels(box: tuple[float, float, float, float],
               shape: tuple[int, int]) -> tuple[slice, slice]:
    """The (rows, cols) slices of the pixels a box touches, within an image of ``shape``."""
    height, width = shape
    x1, y1, x2, y2 = box
    c0 = min(width, max(0, math.floor(x1)))
    c1 = min(width, max(c0, math.ceil(x2)))
    r0 = min(height, max(0, math.floor(y1)))
    r1 = min(height, max(r0, math.ceil(y2)))
    return slice(r0, r1), slice(c0, c1)


def region_detection(class_name: str, score: float, box: tuple[float, float, float, float],
                     frame: CameraFrame,
                     mask: npt.NDArray[np.bool_] | None = None) -> Detection:
    """The detection of ``box`` (image pixels, x1 y1 x2 y2), with ``mask`` (H x W) when the
    detector gives one: pixels and depth then come from the mask, the centre is its centroid."""
    depth = frame.depth_mm
    if mask is not None and mask.any():
        rows, cols = np.nonzero(mask)
        pixels = int(rows.size)
        readings = depth[rows, cols]
        v, u = float(rows.mean()), float(cols.mean())
    else:
        region = box_pixels(box, depth.shape[:2])
        readings = depth[region].reshape(-1)
        pixels = int(readings.size)
        # Box coordinates are pixel edges; the intrinsics count pixel centres from 0.
        u = (box[0] + box[2]) / 2.0 - 0.5
        v = (box[1] + box[3]) / 2.0 - 0.5
    valid = readings[readings > 0]
    position = None
    if valid.size:
        z = float(np.median(valid)) / 1000.0
        k = frame.intrinsics
        position = ((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z)
    x1, y1, x2, y2 = (float(c) for c in box)
    return Detection(class_name, float(score), (x1, y1, x2, y2), "", position, pixels)
