"""The simulated RGB-D camera's Kinect-like depth noise (its configuration: objnav.world.camera)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def kinect_noise(depth_m: npt.NDArray[np.float64], rng: np.random.Generator) -> npt.NDArray[np.float64]:
    """Axial noise growing with the square of the distance (Nguyen et al., 2012)."""
    sigma = 0.0012 + 0.0019 * (depth_m - 0.4) ** 2
    noise = rng.normal(0.0, 1.0, depth_m.shape)
    # No reading (inf) stays no reading; the draw is made for every pixel all the same, so the
    # stream of random numbers does not depend on what is in view.
    return np.where(np.isfinite(depth_m), depth_m + noise * np.where(np.isfinite(sigma), sigma, 0.0),
                    depth_m)
