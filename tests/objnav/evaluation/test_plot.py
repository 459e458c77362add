"""The evaluation picture: a real PNG with both panels drawn."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.image import imread

from objnav.evaluation import evaluate_trajectories, read_tum
from objnav.evaluation.plot import render_png
from objnav.paths import datasets_dir


def test_render_png_draws_both_panels() -> None:
    folder = datasets_dir() / "tum-fr1_xyz"
    evaluation = evaluate_trajectories(read_tum(folder / "groundtruth.txt"),
                                       read_tum(folder / "rgbdslam.txt"))
    png = render_png(evaluation, dpi=50)
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    image = imread(io.BytesIO(png))
    assert image.shape[:2] == (250, 600)  # 12 x 5 inches at 50 dpi
    left, right = image[:, :300, :3], image[:, 300:, :3]
    # The ground truth is drawn dark grey in the left panel; the ATE red in the right one.
    dark_grey = np.all(np.abs(left - 0.25) < 0.08, axis=2)
    red = (right[..., 0] > 0.7) & (right[..., 1] < 0.35) & (right[..., 2] < 0.35)
    assert np.count_nonzero(dark_grey) > 200
    assert np.count_nonzero(red) > 200
