"""Fitting an image to a network's fixed input size, and mapping boxes back.

Letterboxing (YOLO's way) scales the image by one factor so it fits, and pads the rest with grey
114 evenly on both sides; stretching scales each axis on its own. Either way the mapping is an
axis-aligned scale plus offset, so boxes map back exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from objnav.detector_kinds import Fit

PAD_VALUE = 114  # the grey YOLO trains its letterboxed images with


@dataclass(frozen=True)
class Placement:
    """Where the image lies in the network input: input = image * scale + offset, per axis."""

    image_size: tuple[int, int]  # (width, height) of the original image
    input_size: tuple[int, int]  # (width, height) of the network input
    scale_x: float
    scale_y: float
    offset_x: int
    offset_y: int

    def to_input(self, boxes: npt.ArrayLike) -> npt.NDArray[np.float64]:
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).copy()
        b[:, 0::2] = b[:, 0::2] * self.scale_x + self.offset_x
        b[:, 1::2] = b[:, 1::2] * self.scale_y + self.offset_y
        return b

    def to_image(self, boxes: npt.ArrayLike, clip: bool = True) -> npt.NDArray[np.float64]:
        """Boxes (x1, y1, x2, y2) in input pixels mapped to image pixels, clipped to the image."""
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).copy()
        b[:, 0::2] = (b[:, 0::2] - self.offset_x) / self.scale_x
        b[:, 1::2] = (b[:, 1::2] - self.offset_y) / self.scale_y
        if clip:
            width, height = self.image_size
            b[:, 0::2] = np.clip(b[:, 0::2], 0.0, float(width))
            b[:, 1::2] = np.clip(b[:, 1::2], 0.0, float(height))
        return b


def place(image_size: tuple[int, int], input_size: tuple[int, int],
          fit: Fit = Fit.LETTERBOX) -> Placement:
    width, height = image_size
    in_width, in_height = input_size
    if min(width, height, in_width, in_height) <= 0:
        raise ValueError(f"image {image_size} and input {input_size} sizes must be positive")
    if fit is Fit.STRETCH:
        return Placement(image_size, input_size, in_width / width, in_height / height, 0, 0)
    ratio = min(in_width / width, in_height / height)
    new_width = min(in_width, max(1, round(width * ratio)))
    new_height = min(in_height, max(1, round(height * ratio)))
    # The scale per axis is the one actually applied after rounding, so the inverse is exact.
    return Placement(image_size, input_size, new_width / width, new_height / height,
                     (in_width - new_width) // 2, (in_height - new_height) // 2)


def fit_image(rgb: npt.NDArray[np.uint8], input_size: tuple[int, int],
              fit: Fit = Fit.LETTERBOX) -> tuple[npt.NDArray[np.uint8], Placement]:
    """``rgb`` (H x W x 3) resized (bilinear) and padded to ``input_size`` (width, height)."""
    import cv2

    height, width = rgb.shape[:2]
    placement = place((width, height), input_size, fit)
    new_width = round(width * placement.scale_x)
    new_height = round(height * placement.scale_y)
    resized = (rgb if (new_width, new_height) == (width, height)
               else cv2.resize(rgb, (new_width, new_height), interpolation=cv2.INTER_LINEAR))
    in_width, in_height = input_size
    canvas = np.full((in_height, in_width, rgb.shape[2]), PAD_VALUE, dtype=np.uint8)
    x0, y0 = placement.offset_x, placement.offset_y
    canvas[y0:y0 + new_height, x0:x0 + new_width] = resized
    return canvas, placement
